"""The path-following controller: steering law (avatar, Stanley or pure pursuit) + speed law + rules.

One :class:`Controller` per run. Each tick it takes the navigation estimate,
the sensors' event flags, the car's measured speed and wheel angle and the
road friction, and returns a :class:`~cosim.world.state.ControlCommand`
(requested speed, steering-angle rate, the reason for the speed, done).

Speed = the smallest of: the seed's speed tiers (C8 step 7, from the heading
change over the next 10 m and the target wheel angle), the car's maximum, the
energy speed cap (floored at 1 m/s as in the seed), the planned stop at the
goal, and every active traffic rule (:mod:`cosim.control.rules`); then the
acceleration limit and the braking limit mu*g per tick.

The command's ``reason`` names the binding limit: 'cruise' (straight tier or
the car's maximum), 'curve' (a curve tier), 'energy_cap', 'speed_limit',
'crosswalk', 'inherent_collision', 'goal', 'stop_sign', 'red_light', 'person',
'off_path' (the estimate is farther than off_path_stop_m from the path: stop
and wait for a replan), 'energy_empty'. ``done`` latches once the car stands
within goal_tolerance_m of the goal, or stands with the battery empty.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from cosim.control import _core
from cosim.control.rules import RuleParams, SpeedLimit, TrafficRules, pick_limit
from cosim.errors import CosimError
from cosim.scenario import ControllerConfig, VehicleConfig
from cosim.world.state import ControlCommand, EventFlags, Estimate, ReferencePath, wrap_angle

#: the seed's stp grid (C6): 0.001 ... 0.1
STP_MIN = 0.001
STP_MAX = 0.1


class ControlError(CosimError, ValueError):
    """Bad input to control (path, stp, controller kind); the message names it and the fix."""


@dataclass
class ControllerState:
    """Internal state worth logging each tick."""

    kind: str
    path_index: int = 0                 # nearest sample to the car (monotone)
    avatar_index: int = 0               # sample the steering aims at (avatar / front axle / goal point)
    cross_track_error_m: float = 0.0    # signed, car left of the path positive
    heading_error_rad: float = 0.0      # path heading minus car heading
    remaining_m: float = math.inf       # path left to the goal
    steer_target_rad: float = 0.0       # wheel angle the steering law asks for
    heading_change_ahead_rad: float = 0.0
    v_target_mps: float = 0.0           # binding speed limit before the rate limits
    reason: str = "cruise"
    rule_state: str = "idle"
    stop_sign_timer_s: float = 0.0
    done: bool = False




def ahead_distance_m(stp: float, spacing_m: float) -> float:
    """Avatar look-ahead: ceil(1/stp) samples (C5) at the path's sample spacing."""
    return math.ceil(1.0 / stp - 1e-9) * spacing_m


def check_stp(stp: float) -> float:
    if not isinstance(stp, (int, float)) or not math.isfinite(stp) or not 0.0 < stp <= 1.0:
        raise ControlError(f"controller.stp: {stp!r} is not a look-ahead step in (0, 1] "
                           f"(seed range {STP_MIN}..{STP_MAX}; or \"auto\" to tune it)")
    return float(stp)


def control_params(vehicle: VehicleConfig, controller: ControllerConfig, dt_s: float,
                   stp: float, spacing_m: float) -> np.ndarray:
    """The parameter vector of the compiled kernels (see ``_core.P_*``)."""
    p = np.zeros(_core.N_PARAMS)
    p[_core.P_DT] = dt_s
    p[_core.P_WHEELBASE] = vehicle.wheelbase_m
    p[_core.P_PHI_MAX] = vehicle.max_steer_rad
    p[_core.P_RATE_MAX] = vehicle.max_steer_rate_radps
    p[_core.P_GAIN] = controller.steering_gain
    p[_core.P_ACCEL] = vehicle.max_accel_mps2
    p[_core.P_V_MAX] = vehicle.max_speed_mps
    p[_core.P_AHEAD_M] = ahead_distance_m(stp, spacing_m)
    p[_core.P_STEER_V_FLOOR] = controller.steer_speed_floor_mps
    p[_core.P_COMPLEXITY_M] = 10.0
    p[_core.P_STANLEY_K] = controller.stanley_gain
    p[_core.P_STANLEY_SOFT] = controller.stanley_softening_mps
    p[_core.P_PP_GAIN] = controller.pure_pursuit_lookahead_gain_s
    p[_core.P_PP_MIN] = controller.pure_pursuit_min_lookahead_m
    p[_core.P_BRAKE_FRACTION] = controller.brake_planning_fraction
    p[_core.P_GOAL_TOL] = controller.goal_tolerance_m
    p[_core.P_AVATAR_LEAD_S] = controller.avatar_min_lead_s
    p[_core.P_SPEED_WHEEL] = 1.0 if controller.speed_tier_wheel == "path" else 0.0
    p[_core.P_AVATAR_HORIZON] = _core.DISTANCE_LAW_HORIZON if controller.avatar_wheel_law == "distance" else 0.0
    return p


def path_arrays(path: ReferencePath) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Contiguous float64 (xy, heading, s) of a path, checked."""
    xy = np.ascontiguousarray(path.xy, dtype=np.float64)
    heading = np.ascontiguousarray(path.heading, dtype=np.float64)
    s_m = np.ascontiguousarray(path.s_m, dtype=np.float64)
    n = len(xy)
    if xy.ndim != 2 or xy.shape[1] != 2 or n < 2:
        raise ControlError(f"reference path: needs (N, 2) samples with N >= 2, got shape {xy.shape}")
    if heading.shape != (n,) or s_m.shape != (n,):
        raise ControlError(f"reference path: heading {heading.shape} and s_m {s_m.shape} must be ({n},)")
    if not (np.all(np.isfinite(xy)) and np.all(np.isfinite(heading)) and np.all(np.isfinite(s_m))):
        raise ControlError("reference path: samples contain NaN or inf")
    if np.any(np.diff(s_m) < 0):
        raise ControlError("reference path: s_m must not decrease")
    return xy, heading, s_m


class Controller:
    """Follows a reference path and obeys the traffic rules; see the module docstring."""

    def __init__(self, kind: str, path: ReferencePath, vehicle: VehicleConfig, config: ControllerConfig,
                 dt_s: float, stp: float = STP_MAX, retune_stp: Callable[[ReferencePath], float] | None = None):
        if kind not in _core.KIND_CODES:
            raise ControlError(f"controller.kind: {kind!r} is not one of {sorted(_core.KIND_CODES)}")
        self.kind = kind
        self._kind_code = _core.KIND_CODES[kind]
        self.vehicle = vehicle
        self.config = config
        self.dt_s = float(dt_s)
        self.stp = check_stp(stp)
        self.v_max_mps = vehicle.max_speed_mps
        self.rules = TrafficRules(RuleParams(
            stop_margin_m=config.stop_margin_m, person_margin_m=config.person_margin_m,
            stop_sign_wait_s=config.stop_sign_wait_s, stop_sign_rearm_m=config.stop_sign_rearm_m,
            crosswalk_speed_mps=config.crosswalk_speed_mps,
            inherent_collision_speed_mps=config.inherent_collision_speed_mps,
            follow_standstill_gap_m=config.follow_standstill_gap_m, follow_headway_s=config.follow_headway_s))
        self._v_cmd = 0.0
        self._done = False
        self._retune_stp = None
        self.replace_path(path)
        #: the look-ahead of each later path (a replan), when stp is tuned per path ("auto"); None: stp is kept
        self._retune_stp = retune_stp

    # ------------------------------------------------------------------ path
    def replace_path(self, path: ReferencePath) -> None:
        """Follow a new path (replanning): progress restarts at the sample nearest the car.

        With a look-ahead tuned per path (``retune_stp``), the new path gets its own (a pass's short
        lane change needs a shorter one than the straight road it was tuned on).
        """
        xy, heading, s_m = path_arrays(path)
        if self._retune_stp is not None:
            self.stp = check_stp(self._retune_stp(path))
        self.path = path
        self._xy, self._heading, self._s = xy, heading, s_m
        spacing = float(s_m[-1]) / (len(s_m) - 1) if s_m[-1] > 0 else path.sample_spacing_m
        self._params = control_params(self.vehicle, self.config, self.dt_s, self.stp, spacing)
        self._xy_front = _core.front_axle_path(xy, heading, self.vehicle.wheelbase_m)
        self._k_ref = 0
        self._k_front = 0
        self._needs_locate = True
        self._done = False
        self._done_reason = "goal"
        self.rules.forget_signs()
        self._lane_limits = _limit_drops(path)
        self._s_car = 0.0
        self._state = ControllerState(kind=self.kind)

    def _locate(self, x: float, y: float) -> None:
        """First tick on a path: nearest sample among the first stretch (a replanned path starts at the car)."""
        n_first = int(np.searchsorted(self._s, self._s[0] + 20.0)) + 1
        d2 = np.sum((self._xy[:n_first] - (x, y)) ** 2, axis=1)
        self._k_ref = int(np.argmin(d2))
        self._k_front = self._k_ref
        self._needs_locate = False

    def _lane_speed(self, s_car: float, v: float, decel_plan_mps2: float, dt: float) -> float | None:
        """The lanes' speed limit here, or the speed from which the car is down to a lower one ahead in time."""
        if self._lane_limits is None:
            return None
        s_start, v_lim = self._lane_limits
        i = int(np.searchsorted(s_start, s_car, side="right")) - 1
        out = float(v_lim[max(i, 0)])
        reach = s_car + v * v / (2.0 * decel_plan_mps2) + 2.0 * v * dt + 1.0
        for j in range(i + 1, len(s_start)):
            if s_start[j] > reach:
                break
            out = min(out, _core.approach_speed(float(s_start[j]) - s_car, float(v_lim[j]), decel_plan_mps2, dt))
        return out if math.isfinite(out) else None

    @property
    def state(self) -> ControllerState:
        return self._state

    # ------------------------------------------------------------------ tick
    def step(self, time_s: float, estimate: Estimate, flags: EventFlags, v_mps: float, phi_rad: float,
             mu: float) -> ControlCommand:
        """One control tick: speed and steering-rate commands from the estimate, flags and car state."""
        if not (math.isfinite(estimate.x) and math.isfinite(estimate.y) and math.isfinite(estimate.theta)):
            raise ControlError(f"control: estimate is not finite ({estimate.x}, {estimate.y}, {estimate.theta})")
        if not mu > 0:
            raise ControlError(f"control: road friction mu must be > 0, got {mu}")
        x, y, theta = float(estimate.x), float(estimate.y), wrap_angle(float(estimate.theta))
        v = max(float(v_mps), 0.0)
        phi = float(phi_rad)
        if self._needs_locate:
            self._locate(x, y)
        (self._k_ref, self._k_front, target_index, lateral, heading_error, phi_target, theta_safe,
         dist_target, remaining, s_car, phi_speed) = _core.track(
            self._kind_code, self._xy, self._heading, self._s, self._xy_front, self._k_ref, self._k_front,
            x, y, theta, v, phi, self._params)
        self._s_car = s_car
        dt = self.dt_s
        brake = mu * _core.GRAVITY_MPS2
        brake_plan = brake * self.config.brake_planning_fraction

        v_tier, tier = _core.seed_speed(theta_safe, phi_speed, dist_target)
        limits = [SpeedLimit(v_tier, "cruise" if tier == 0 else "curve"),
                  SpeedLimit(self.v_max_mps, "cruise")]
        cap = estimate.speed_cap_mps
        if cap is not None and not math.isnan(cap) and cap < self.v_max_mps:
            limits.append(SpeedLimit(max(cap, self.config.min_speed_cap_mps), "energy_cap"))
        limits.append(SpeedLimit(_core.stop_speed_from(remaining, v, brake_plan, dt), "goal"))
        if abs(lateral) > self.config.off_path_stop_m:
            # lost (estimate far from the path, e.g. kidnapped): stop rather than chase it; replan
            limits.append(SpeedLimit(0.0, "off_path"))
        limits += self.rules.limits(time_s, flags, s_car, v, self._v_cmd, brake_plan, dt, brake)
        lane = self._lane_speed(s_car, v, brake_plan, dt)
        if lane is not None:
            limits.append(SpeedLimit(lane, "speed_limit"))
        if self._done:
            limits.append(SpeedLimit(0.0, self._done_reason))
        binding = pick_limit(limits)

        v_cmd, rate = _core.finish(binding.v_mps, self._v_cmd, phi_target, phi, self.vehicle.max_accel_mps2,
                                   brake, dt, self.config.steering_gain, self.vehicle.max_steer_rate_radps)
        self._v_cmd = v_cmd
        standing = v_cmd == 0.0 and v <= _core.STANDSTILL_MPS
        if not self._done and standing and (
                binding.reason == "energy_empty"
                or (binding.reason == "goal" and remaining <= self.config.goal_tolerance_m)):
            self._done = True
            self._done_reason = binding.reason

        self._state = ControllerState(
            kind=self.kind, path_index=int(self._k_ref), avatar_index=int(target_index),
            cross_track_error_m=float(lateral), heading_error_rad=float(heading_error),
            remaining_m=float(remaining), steer_target_rad=float(phi_target),
            heading_change_ahead_rad=float(theta_safe), v_target_mps=float(binding.v_mps),
            reason=binding.reason, rule_state=self.rules.state,
            stop_sign_timer_s=float(self.rules.stop_sign_timer_s), done=self._done)
        return ControlCommand(v_cmd=float(v_cmd), steer_rate_cmd=float(rate), reason=binding.reason,
                              done=self._done)


def _limit_drops(path: ReferencePath) -> tuple[np.ndarray, np.ndarray] | None:
    """(arc length where each stretch of one lane speed limit starts, its limit), or None without limits."""
    lim = path.speed_limit_mps
    if lim is None or len(lim) != len(path.s_m):
        return None
    lim = np.asarray(lim, float)
    starts = np.concatenate([[0], np.nonzero(np.diff(lim) != 0)[0] + 1])
    return np.asarray(path.s_m, float)[starts], lim[starts]
