"""Traffic rules and events as speed limits: each active rule bounds the speed and names itself.

Inputs are the sensors' :class:`~cosim.world.state.EventFlags`, whose
distances are metres along the path from the car's front to the near edge of
the zone (or to the person). Stops are planned: the speed is bounded by the
largest speed from which the car can still stop at the stop point with the
planning deceleration (a share of mu*g), so braking starts at the real stopping
distance v^2/(2*mu*g) and is never abrupt when the flag comes in time.

Departures from the seed (seed-algorithms.md C8, C9, W2, X), made knowingly:
- red light and person stop *before* the zone / person (the seed's end-stop
  1 m/s overrode both in the last 2 m of path; here the goal is one more limit
  and the smallest limit wins);
- stop sign: a full stop (speed ~0), then 2 s counted from standstill (the seed:
  3 s from detection), then the same sign is never stopped for again; a sign
  further along the path re-arms the rule (the seed: 20 s re-arm timer);
- crosswalk and inherent collision really slow the car (the seed's slow-down
  input was overwritten with false);
- battery empty latches: stop and stay stopped;
- car following (not in the seed): behind a vehicle on the path ahead the
  speed is bounded so that the car can stop the standstill gap behind the
  point where the vehicle would stop if it braked at full friction, keeping a
  further time headway (gap = standstill gap + headway * v); every vehicle
  on the path ahead binds, not only the nearest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from cosim.control import _core
from cosim.control.right_of_way import RightOfWayParams, right_of_way
from cosim.world.state import EventFlags

#: a standstill this close to (or past) the stop-sign stop point counts as the sign's full stop
STOP_SIGN_REACHED_M = 1.0

#: when two limits are equal, the earlier reason is the one reported
REASON_PRIORITY = ("energy_empty", "off_path", "person", "red_light", "stop_sign", "stop_link", "yield",
                   "crossing_person", "goal", "vehicle_ahead",
                   "inherent_collision",
                   "crosswalk", "speed_limit", "energy_cap", "curve", "cruise")


@dataclass(frozen=True)
class RuleParams:
    """Figures of the rules (from ControllerConfig), SI."""

    stop_margin_m: float = 0.5
    person_margin_m: float = 1.5
    stop_sign_wait_s: float = 2.0
    stop_sign_rearm_m: float = 3.0
    crosswalk_speed_mps: float = 2.0
    inherent_collision_speed_mps: float = 1.0
    follow_standstill_gap_m: float = 2.5
    follow_headway_s: float = 1.5


@dataclass(frozen=True)
class SpeedLimit:
    """An upper bound on the speed command and the rule that set it."""

    v_mps: float
    reason: str


def pick_limit(limits: list[SpeedLimit]) -> SpeedLimit:
    """The binding limit: the smallest speed; ties go to the more important reason."""
    rank = {r: i for i, r in enumerate(REASON_PRIORITY)}
    return min(limits, key=lambda lim: (lim.v_mps, rank.get(lim.reason, len(rank))))


class TrafficRules:
    """State machine of the traffic rules for one run (red-light commitment, stop-sign memory, battery latch)."""

    def __init__(self, params: RuleParams):
        self.params = params
        self.reset()

    def reset(self) -> None:
        """Back to the start of a run: no sign handled, battery not empty."""
        self.energy_empty = False
        self.forget_signs()

    def forget_signs(self) -> None:
        """Forget the sign and light memory (positions refer to a path that was replaced)."""
        self.red_light_stopping = False
        self.full_stop_link = ""          # the SUMO link a full stop was made for (right of way)
        self.arrived_link = ""            # the all-way stop the ego's arrival was noted for, when, and who
        self.arrived_time_s = math.nan    # was there first
        self.arrived_first: tuple[str, ...] = ()
        self.waiting_for: tuple[str, ...] = ()
        self._forget_stop_sign()

    def _forget_stop_sign(self) -> None:
        self.stop_sign_phase = "none"     # none | approach | waiting | cleared
        self.stop_sign_at_m = math.nan    # arc length of the sign being handled (path frame of the car)
        self.stop_sign_wait_start_s = math.nan
        self.stop_sign_timer_s = 0.0
        self._stop_sign_seen_last = False
        self._stop_sign_dropped = False

    @property
    def state(self) -> str:
        parts = []
        if self.red_light_stopping:
            parts.append("red_light:stopping")
        if self.stop_sign_phase != "none":
            parts.append(f"stop_sign:{self.stop_sign_phase}")
        if self.energy_empty:
            parts.append("energy_empty")
        return ",".join(parts) or "idle"

    def limits(self, time_s: float, flags: EventFlags, s_car_m: float, v_mps: float,
               v_prev_cmd_mps: float, decel_plan_mps2: float, dt_s: float,
               brake_mps2: float | None = None) -> list[SpeedLimit]:
        """Speed limits of every active rule at this tick (may be empty).

        ``brake_mps2`` is the full friction deceleration mu*g (what a vehicle ahead can brake with);
        None = ``decel_plan_mps2``.
        """
        p = self.params
        out: list[SpeedLimit] = []

        def stop_at(distance_m: float) -> float:
            return _core.stop_speed_from(max(distance_m, 0.0), v_mps, decel_plan_mps2, dt_s)

        if flags.energy_empty:
            self.energy_empty = True
        if self.energy_empty:
            out.append(SpeedLimit(0.0, "energy_empty"))

        if flags.person:
            d = flags.person_distance_m
            # a person in view with no distance: stop now
            out.append(SpeedLimit(0.0 if not math.isfinite(d) else stop_at(d - p.person_margin_m), "person"))

        if flags.red_light:
            d = flags.red_light_distance_m
            if not math.isfinite(d):
                out.append(SpeedLimit(0.0, "red_light"))
            elif d > 0.0:
                self.red_light_stopping = True
                out.append(SpeedLimit(stop_at(d - p.stop_margin_m), "red_light"))
            elif self.red_light_stopping:
                # braking for this red light but the front got into the zone (flag too late for the
                # friction): stop as soon as possible rather than accelerate through the red
                out.append(SpeedLimit(0.0, "red_light"))
            # else the light turned red with the front already in the zone: clear the junction
        else:
            self.red_light_stopping = False

        lim = self._stop_sign(time_s, flags, s_car_m, v_mps, v_prev_cmd_mps, stop_at)
        if lim is not None:
            out.append(lim)

        link = getattr(flags, "link", None)
        if link is not None or self.full_stop_link:
            since = time_s - self.arrived_time_s if math.isfinite(self.arrived_time_s) else 0.0
            row = right_of_way(link, v_mps, decel_plan_mps2, self.full_stop_link, RightOfWayParams(p.stop_margin_m),
                               self.arrived_link, self.arrived_first, since)
            if row.arrived_link != self.arrived_link:
                self.arrived_time_s = time_s if row.arrived_link else math.nan
            self.full_stop_link, self.waiting_for = row.full_stop_link, row.waiting_for
            self.arrived_link, self.arrived_first = row.arrived_link, row.arrived_first
            if math.isfinite(row.stop_distance_m):
                out.append(SpeedLimit(stop_at(row.stop_distance_m), row.reason))

        if flags.crosswalk:
            d = flags.crosswalk_distance_m
            v_cw = p.crosswalk_speed_mps
            v = v_cw if not math.isfinite(d) else _core.approach_speed(d - 0.5 * v_mps * dt_s, v_cw, decel_plan_mps2, dt_s)
            out.append(SpeedLimit(v, "crosswalk"))

        if flags.vehicle_ahead:
            # every vehicle in the corridor binds (flags made without the list: the nearest one)
            leaders = flags.vehicles_ahead or ((flags.vehicle_ahead_distance_m, flags.vehicle_ahead_speed_mps),)
            out.append(SpeedLimit(min(self.follow_speed(d, v_lead, v_mps, decel_plan_mps2, dt_s, brake_mps2)
                                      for d, v_lead in leaders), "vehicle_ahead"))

        if flags.inherent_collision:
            out.append(SpeedLimit(p.inherent_collision_speed_mps, "inherent_collision"))

        if flags.speed_limit and math.isfinite(flags.speed_limit_mps):
            v_lim = max(flags.speed_limit_mps, 0.0)
            # the zone ahead (when the sensors say how far): be down to the limit on entering it
            d = getattr(flags, "speed_limit_distance_m", math.inf)
            if math.isfinite(d) and d > 0.0:
                v_lim = _core.approach_speed(d - 0.5 * v_mps * dt_s, v_lim, decel_plan_mps2, dt_s)
            out.append(SpeedLimit(v_lim, "speed_limit"))
        return out

    def follow_speed(self, distance_m: float, leader_speed_mps: float, v_mps: float, decel_plan_mps2: float,
                     dt_s: float, brake_mps2: float | None = None) -> float:
        """Largest speed that keeps the car able to stop the standstill gap behind a vehicle ahead.

        The vehicle ahead (at ``distance_m`` from the car's front, moving at ``leader_speed_mps`` along the
        path) could brake at full friction and stop v_l^2/(2*mu*g) further on; the car plans its own stop,
        with the planning deceleration like every stop rule, the standstill gap plus headway * v before that
        point, with v the speed commanded (so the limit does not ring). A vehicle coming towards the car counts as standing.
        """
        p = self.params
        if not math.isfinite(distance_m):
            return 0.0                     # seen but no distance: stop now
        v_lead = max(leader_speed_mps, 0.0) if math.isfinite(leader_speed_mps) else 0.0
        brake = decel_plan_mps2 if brake_mps2 is None or not brake_mps2 > 0.0 else brake_mps2
        leader_stop_m = v_lead * v_lead / (2.0 * brake)
        room_m = distance_m + leader_stop_m - p.follow_standstill_gap_m
        return _core.headway_stop_speed(max(room_m, 0.0), p.follow_headway_s, v_mps, decel_plan_mps2, dt_s)

    def _stop_sign(self, time_s, flags, s_car_m, v_mps, v_prev_cmd_mps, stop_at) -> SpeedLimit | None:
        p = self.params
        seen = bool(flags.stop_sign)
        d = flags.stop_sign_distance_m
        d = max(d, 0.0) if math.isfinite(d) else 0.0
        implied_at = s_car_m + d
        if not seen and self._stop_sign_seen_last:
            self._stop_sign_dropped = True
        self._stop_sign_seen_last = seen

        if self.stop_sign_phase == "cleared" and seen and self._stop_sign_dropped \
                and implied_at > self.stop_sign_at_m + p.stop_sign_rearm_m:
            self.stop_sign_phase = "none"          # a new sign further along
        if self.stop_sign_phase == "none" and seen:
            self.stop_sign_phase = "approach"
            self.stop_sign_at_m = implied_at
        if self.stop_sign_phase == "approach":
            if seen:
                self.stop_sign_at_m = implied_at   # refine while in view; keep it when lost
            to_stop_point_m = self.stop_sign_at_m - s_car_m - p.stop_margin_m
            standing = v_mps <= _core.STANDSTILL_MPS and v_prev_cmd_mps <= 0.0
            # standing still for another reason far before the sign is not the sign's stop
            if standing and to_stop_point_m <= STOP_SIGN_REACHED_M:
                self.stop_sign_phase = "waiting"
                self.stop_sign_wait_start_s = time_s
            else:
                return SpeedLimit(stop_at(to_stop_point_m), "stop_sign")
        if self.stop_sign_phase == "waiting":
            self.stop_sign_timer_s = time_s - self.stop_sign_wait_start_s
            if self.stop_sign_timer_s + 1e-9 < p.stop_sign_wait_s:
                return SpeedLimit(0.0, "stop_sign")
            self.stop_sign_phase = "cleared"
            self._stop_sign_dropped = not seen
        return None
