"""Control honours the lanes' speed limits the path carries (lanes mode): down to a lower limit before it starts."""

from __future__ import annotations

import dataclasses

import numpy as np

from cosim.control import Controller, KinematicCar
from cosim.control import synthetic as sy
from cosim.control.closed_loop import run_closed_loop
from cosim.scenario import Scenario

SC = Scenario()


def _run(limits_fn):
    path = sy.straight_path(80.0)
    if limits_fn is not None:
        path = dataclasses.replace(path, speed_limit_mps=limits_fn(path.s_m))
    ctrl = Controller("avatar", path, SC.vehicle, SC.controller, 0.1, stp=0.5)
    car = KinematicCar.on_path_start(path, vehicle=SC.vehicle, dt_s=0.1)
    log = run_closed_loop(ctrl, car, max_time_s=80.0, mu_fn=lambda t: 0.7)
    return log, log.array("x"), log.array("v")


def test_a_slow_lane_ahead_is_entered_at_its_limit_and_kept():
    slow_from_m, slow_mps = 40.0, 2.0
    log, x, v = _run(lambda s: np.where(s < slow_from_m, 8.33, slow_mps))
    assert log.done
    assert v[x < 30.0].max() > 5.0                # the car's own maximum before (20 km/h < 30 km/h lane)
    assert v[x >= slow_from_m].max() <= slow_mps + 0.05
    assert (np.array(log.reason)[(x > slow_from_m) & (x < 70.0)] == "speed_limit").all()


def test_without_lane_limits_the_speed_is_the_car_s():
    _, x, v = _run(None)
    assert v[(x > 40.0) & (x < 60.0)].min() > 5.0
