"""A closed loop of one controller and the kinematic car, with perfect navigation.

For tests, tuning checks and benchmarks: the estimate is the true pose (or the
caller's noisy version), the flags come from a caller's function of the car and
time (so a test synthesises them from geometry), and every tick is logged.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from cosim.control import _core
from cosim.control.controller import Controller
from cosim.control.kinematic import KinematicCar
from cosim.world.state import ControlCommand, EventFlags, Estimate

FlagsFn = Callable[[float, KinematicCar, Controller], EventFlags]


@dataclass
class LoopLog:
    """One row per tick (before the car moves), SI."""

    time_s: list[float] = field(default_factory=list)
    x: list[float] = field(default_factory=list)
    y: list[float] = field(default_factory=list)
    theta: list[float] = field(default_factory=list)
    v: list[float] = field(default_factory=list)
    phi: list[float] = field(default_factory=list)
    v_cmd: list[float] = field(default_factory=list)
    steer_rate_cmd: list[float] = field(default_factory=list)
    reason: list[str] = field(default_factory=list)
    #: true cross-track and heading error of the car (not of the estimate)
    cross_track_error_m: list[float] = field(default_factory=list)
    heading_error_rad: list[float] = field(default_factory=list)
    remaining_m: list[float] = field(default_factory=list)
    done: bool = False
    end_time_s: float = 0.0

    def array(self, name: str) -> np.ndarray:
        return np.asarray(getattr(self, name))


class TrueError:
    """Cross-track and heading error of a pose against the controller's current path (monotone search)."""

    def __init__(self, controller: Controller):
        self.controller = controller
        self._path = None
        self._k = 0

    def errors(self, x: float, y: float, theta: float) -> tuple[float, float]:
        c = self.controller
        if self._path is not c.path:
            self._path = c.path
            d2 = np.sum((c._xy - (x, y)) ** 2, axis=1)
            self._k = int(np.argmin(d2[: max(2, int(np.searchsorted(c._s, 20.0)))]))
        window = int(np.ceil(2 * car_window_m(c) / max(c.path.sample_spacing_m, 1e-6))) + 1
        self._k = _core.nearest_index(c._xy, self._k, x, y, window)
        _, lateral, _ = _core.project(c._xy, c._s, self._k, x, y)
        return float(lateral), float(_core.wrap(c._heading[self._k] - theta))


def car_window_m(c: Controller) -> float:
    return max(c.v_max_mps, 1.0) * c.dt_s


def run_closed_loop(controller: Controller, car: KinematicCar, *, max_time_s: float = 300.0,
                    flags_fn: FlagsFn | None = None, mu_fn: Callable[[float], float] | None = None,
                    estimate_fn: Callable[[KinematicCar], Estimate] | None = None) -> LoopLog:
    """Step controller and car until the controller says done or max_time_s passes."""
    log = LoopLog()
    truth = TrueError(controller)
    dt = car.dt_s
    n = int(round(max_time_s / dt))
    t = 0.0
    for k in range(n):
        t = k * dt
        est = estimate_fn(car) if estimate_fn else Estimate(x=car.x, y=car.y, theta=car.theta)
        flags = flags_fn(t, car, controller) if flags_fn else EventFlags()
        mu = mu_fn(t) if mu_fn else 0.7
        cmd: ControlCommand = controller.step(t, est, flags, car.v, car.phi, mu)
        st = controller.state
        log.time_s.append(t)
        log.x.append(car.x)
        log.y.append(car.y)
        log.theta.append(car.theta)
        log.v.append(car.v)
        log.phi.append(car.phi)
        log.v_cmd.append(cmd.v_cmd)
        log.steer_rate_cmd.append(cmd.steer_rate_cmd)
        log.reason.append(cmd.reason)
        e_ct, e_h = truth.errors(car.x, car.y, car.theta)
        log.cross_track_error_m.append(e_ct)
        log.heading_error_rad.append(e_h)
        log.remaining_m.append(st.remaining_m)
        if cmd.done:
            log.done = True
            break
        car.step(cmd.v_cmd, cmd.steer_rate_cmd, mu)
    log.end_time_s = t
    return log
