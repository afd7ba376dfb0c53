"""The navigation estimator: a filter core plus gating, kidnap detection, GPS latency and the energy cap.

One :meth:`Estimator.step` per tick: predict from the odometry increment and
the visual-odometry heading increment, then update with GPS + compass when a
fix arrived (compass alone otherwise). A fix whose innovation lies outside
the ``gate_probability`` chi-square gate is rejected; ``kidnap_fixes``
consecutive rejected fixes that agree with one another mean the car was
moved (a kidnap): the state is reset to the fix with a large covariance and
:attr:`Estimate.kidnap_detected` is set for that tick.

Departures from the seed (N2, X): the heading is predicted from the visual
odometry increment, not copied from the true heading; the process noise is
the odometry error (not 0.001 through F) and the measurement noise the
sensors' own sigmas (not 0.1); no noise is added after the filter; the
filter runs every tick, also while stopped.
"""

from __future__ import annotations

import math
from collections import deque
from typing import TYPE_CHECKING

import numpy as np
from scipy.special import gammaincinv

from cosim.errors import CosimError
from cosim.navigation.energy import PathProgress, energy_speed_cap_mps
from cosim.navigation.filters import FastEKF
from cosim.scenario import Scenario
from cosim.world.state import Estimate, ReferencePath, wrap_angle

if TYPE_CHECKING:  # pragma: no cover
    from cosim.navigation.suite import SensorReadings

#: the filter cores by ``navigation.filter`` name; filterpy's (the reference and the UKF) load filterpy
#: only when a run picks one
FILTERS = {"ekf": "FastEKF", "ekf_filterpy": "FilterpyEKF", "ukf": "FilterpyUKF"}


def chi2_quantile(p: float, dof: int) -> float:
    """The chi-square quantile ``scipy.stats.chi2.ppf(p, dof)``, bit for bit, without loading scipy.stats (~0.8 s)."""
    return float(2.0 * gammaincinv(dof / 2, p))


class EstimatorError(CosimError, ValueError):
    """Bad estimator input (unknown filter, malformed pose or covariance)."""


class Estimator:
    """Pose estimation for one run (see the module docstring). Build it with :func:`make_estimator`."""

    def __init__(self, core, scenario: Scenario, path: ReferencePath | None = None):
        s, nav = scenario.sensors, scenario.navigation
        self.core = core
        self.filter_name = core.name
        self.r_pos = max(s.gps_sigma_m, 1e-4) ** 2
        self.r_theta = max(s.compass_sigma_rad, 1e-5) ** 2
        odo_sigma = nav.odometry_sigma_m if nav.odometry_sigma_m is not None else 3.0 * s.odometry_drift_m + 1e-3
        self.q_pos = odo_sigma ** 2
        self.q_theta = max(s.visual_odometry_sigma_rad, 1e-6) ** 2
        self.gate_d2_pose = chi2_quantile(nav.gate_probability, 3)
        self.gate_d2_heading = chi2_quantile(nav.gate_probability, 1)
        self.kidnap_fixes = nav.kidnap_fixes
        self.reset_sigma_m = max(1.0, 3.0 * s.gps_sigma_m)
        self.reset_sigma_rad = max(0.1, 3.0 * s.compass_sigma_rad)
        self.dt_s = scenario.simulation.dt_s
        self.idle_power_W = scenario.vehicle.idle_power_W
        self.max_speed_mps = scenario.vehicle.max_speed_mps
        self.progress = PathProgress(path) if path is not None and len(path) else None
        # dead-reckoned displacement so far, to carry a late (latency) fix to the present
        self._dr_x = self._dr_y = 0.0
        latency_ticks = int(round(s.gps_latency_s / self.dt_s))
        self._dr_history: deque[tuple[float, float, float]] = deque(maxlen=latency_ticks + 2)
        self._rejected: list[tuple[float, float, float, float]] = []  # (time, dx, dy, dtheta) offsets
        #: squared Mahalanobis distance of the last innovation (nan when there was none)
        self.last_d2 = float("nan")
        self.ticks = 0

    def set_path(self, path: ReferencePath | None) -> None:
        """A new reference path (after a replan); progress restarts at the sample nearest the estimate."""
        self.progress = PathProgress(path) if path is not None and len(path) else None
        if self.progress is not None:
            x = self.core.x
            self.progress.update(x[0], x[1], reset=True)

    def reset_pose(self, x: float, y: float, theta: float, covariance: np.ndarray | None = None) -> None:
        """Re-initialise the estimate (e.g. the master's PoseReset); covariance defaults to the kidnap reset's."""
        P = covariance if covariance is not None else np.diag(
            [self.reset_sigma_m ** 2, self.reset_sigma_m ** 2, self.reset_sigma_rad ** 2])
        self.core.reset((x, y, theta), P)
        self._rejected.clear()
        if self.progress is not None:
            self.progress.update(x, y, reset=True)

    @property
    def x(self) -> np.ndarray:
        return self.core.x

    @property
    def P(self) -> np.ndarray:
        return self.core.P

    def _shift_to_now(self, fix_time_s: float, now_s: float) -> tuple[float, float]:
        """Dead-reckoned displacement between the fix's measurement time and now (0 without latency)."""
        if fix_time_s >= now_s - 1e-9:
            return 0.0, 0.0
        for t, dx, dy in self._dr_history:
            if abs(t - fix_time_s) < 0.5 * self.dt_s:
                return self._dr_x - dx, self._dr_y - dy
        return 0.0, 0.0

    def _persistent(self, offset: tuple[float, float, float, float]) -> bool:
        """Does this rejected fix's offset from the prediction agree with the previous rejected one?"""
        if not self._rejected:
            return True
        t0, ox, oy, oth = self._rejected[-1]
        gap = max(1.0, (offset[0] - t0) / self.dt_s)
        vp = 2.0 * self.r_pos + gap * self.q_pos
        vt = 2.0 * self.r_theta + gap * self.q_theta
        d2 = ((offset[1] - ox) ** 2 + (offset[2] - oy) ** 2) / vp + wrap_angle(offset[3] - oth) ** 2 / vt
        return d2 <= self.gate_d2_pose

    def step(self, readings: "SensorReadings") -> Estimate:
        core = self.core
        n_m = float(readings.odometry_increment_m)
        theta_before = core.heading
        core.predict(n_m, float(readings.visual_heading_increment_rad), self.q_pos if n_m != 0.0 else 0.0, self.q_theta)
        self._dr_x += n_m * math.cos(theta_before)
        self._dr_y += n_m * math.sin(theta_before)
        self._dr_history.append((readings.time_s, self._dr_x, self._dr_y))
        kidnap = used = rejected = False
        self.last_d2 = float("nan")
        if readings.gps_xy is not None:
            sx, sy = self._shift_to_now(readings.gps_time_s, readings.time_s)
            z = (float(readings.gps_xy[0]) + sx, float(readings.gps_xy[1]) + sy, float(readings.compass_rad))
            prior = core.x
            d2 = core.update_pose(z, self.r_pos, self.r_pos, self.r_theta, self.gate_d2_pose)
            self.last_d2 = d2
            if d2 <= self.gate_d2_pose:
                used = True
                self._rejected.clear()
            else:
                rejected = True
                offset = (readings.time_s, z[0] - prior[0], z[1] - prior[1], wrap_angle(z[2] - prior[2]))
                if not self._persistent(offset):
                    self._rejected.clear()
                self._rejected.append(offset)
                if len(self._rejected) >= self.kidnap_fixes:
                    core.reset(z, np.diag([self.reset_sigma_m ** 2, self.reset_sigma_m ** 2,
                                           self.reset_sigma_rad ** 2]))
                    self._rejected.clear()
                    kidnap = True
        elif readings.compass_rad is not None:
            self.last_d2 = core.update_heading(float(readings.compass_rad), self.r_theta, self.gate_d2_heading)
        x = core.x
        zone_max = self.max_speed_mps
        if readings.flags.speed_limit:
            zone_max = min(zone_max, readings.flags.speed_limit_mps)
        distance_left = self.progress.update(x[0], x[1], reset=kidnap) if self.progress is not None else math.inf
        cap = energy_speed_cap_mps(readings.energy_J, distance_left, self.idle_power_W, zone_max)
        self.ticks += 1
        return Estimate(x=float(x[0]), y=float(x[1]), theta=float(x[2]), covariance=core.P, speed_cap_mps=cap,
                        kidnap_detected=kidnap, gps_used=used, gps_rejected=rejected)


def make_estimator(scenario: Scenario, initial_pose: tuple[float, float, float],
                   initial_covariance: np.ndarray | None = None, path: ReferencePath | None = None,
                   filter: str | None = None) -> Estimator:
    """An estimator for ``scenario.navigation.filter`` ("ekf" fast, "ekf_filterpy" reference, "ukf").

    The initial covariance defaults to one fix's uncertainty:
    diag(gps_sigma^2, gps_sigma^2, compass_sigma^2).
    """
    name = filter or scenario.navigation.filter
    if name not in FILTERS:
        raise EstimatorError(f"navigation.filter: unknown filter {name!r}; choose one of {', '.join(FILTERS)}")
    pose = np.asarray(initial_pose, float)
    if pose.shape != (3,) or not np.all(np.isfinite(pose)):
        raise EstimatorError(f"initial_pose must be three finite numbers (x_m, y_m, theta_rad), got {initial_pose!r}")
    s = scenario.sensors
    if initial_covariance is None:
        P0 = np.diag([max(s.gps_sigma_m, 1e-4) ** 2] * 2 + [max(s.compass_sigma_rad, 1e-5) ** 2])
    else:
        P0 = np.asarray(initial_covariance, float)
        if P0.shape != (3, 3) or not np.allclose(P0, P0.T) or np.any(np.linalg.eigvalsh(P0) <= 0):
            raise EstimatorError("initial_covariance must be a symmetric positive-definite 3x3 matrix")
    if name == "ekf":
        core = FastEKF(pose, P0)
    else:
        from cosim.navigation import filterpy_cores

        core_class = getattr(filterpy_cores, FILTERS[name])
        core = core_class(pose, P0, dt_s=scenario.simulation.dt_s) if name == "ukf" else core_class(pose, P0)
    return Estimator(core, scenario, path)
