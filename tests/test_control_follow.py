"""Control: car following on the kinematic car, the vehicle ahead synthesised from geometry.

The path is straight along +x from the origin; the vehicle ahead is a point
(its rear) moving along the path with a scripted speed, and the flags carry the
distance from the car's front to it and its speed, as the sensors report them.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.control import Controller, KinematicCar
from cosim.control import _core, synthetic as sy
from cosim.control.closed_loop import run_closed_loop
from cosim.control.rules import RuleParams, TrafficRules
from cosim.scenario import Scenario
from cosim.world.state import EventFlags

SC = Scenario()
FRONT_M = SC.vehicle.front_offset_m
GAP_M = SC.controller.follow_standstill_gap_m
HEADWAY_S = SC.controller.follow_headway_s
RANGE_M = SC.sensors.vehicle_range_m
MU = 0.7
DT = 0.1

CARS = pytest.mark.parametrize("speed_ramp", [False, True], ids=["held", "ramp"])


class Leader:
    """A vehicle on the path: rear at ``rear_m`` (arc length), speed following ``speed_fn(t)``, braking at most mu*g."""

    def __init__(self, rear_m: float, speed_fn):
        self.rear_m = rear_m
        self.speed_fn = speed_fn
        self.v = speed_fn(0.0)
        self._t = 0.0

    def advance_to(self, t: float) -> None:
        while self._t < t - 1e-9:
            target = self.speed_fn(self._t)
            self.v = max(target, self.v - MU * _core.GRAVITY_MPS2 * DT)
            self.rear_m += self.v * DT
            self._t += DT


def follow_run(leader: Leader, speed_ramp: bool, max_time_s: float, path_len_m: float = 250.0):
    path = sy.straight_path(path_len_m)
    ctrl = Controller("avatar", path, SC.vehicle, SC.controller, DT, stp=0.02)
    car = KinematicCar.on_path_start(path, speed_ramp=speed_ramp)
    gaps, leader_v = [], []

    def flags(t, car, ctrl):
        leader.advance_to(t)
        gap = leader.rear_m - (car.x + FRONT_M)
        gaps.append(gap)
        leader_v.append(leader.v)
        seen = gap <= RANGE_M
        return EventFlags(vehicle_ahead=seen, vehicle_ahead_distance_m=max(gap, 0.0) if seen else math.inf,
                          vehicle_ahead_speed_mps=leader.v if seen else 0.0)

    log = run_closed_loop(ctrl, car, max_time_s=max_time_s, flags_fn=flags, mu_fn=lambda t: MU)
    return log, np.asarray(gaps), np.asarray(leader_v)


@CARS
def test_stops_the_standstill_gap_behind_a_standing_vehicle(speed_ramp):
    log, gaps, _ = follow_run(Leader(45.0, lambda t: 0.0), speed_ramp, max_time_s=40.0)
    v = log.array("v")
    assert v.max() > 4.0                                  # it drove at speed before the stop
    assert not log.done                                   # stopped behind the vehicle, not at the goal
    assert v[-20:].max() <= _core.STANDSTILL_MPS
    assert gaps.min() >= GAP_M - 0.05
    assert gaps[-1] == pytest.approx(GAP_M, abs=0.6)
    assert log.reason[-1] == "vehicle_ahead"


@CARS
def test_follows_a_slower_vehicle_at_the_headway_gap(speed_ramp):
    leader_speed = 3.0
    log, gaps, _ = follow_run(Leader(25.0, lambda t: leader_speed), speed_ramp, max_time_s=45.0)
    v = log.array("v")
    t = log.array("time_s")
    late = t > 30.0
    assert gaps.min() > GAP_M
    assert v[late] == pytest.approx(leader_speed, abs=0.15)
    want = GAP_M + HEADWAY_S * leader_speed
    # the leader may brake at full friction, the car plans with brake_planning_fraction: a little more room
    assert want - 0.3 <= gaps[late].mean() <= want + 1.0
    assert np.ptp(gaps[late]) < 0.5
    assert {r for r, keep in zip(log.reason, late) if keep} == {"vehicle_ahead"}


@CARS
def test_a_leader_braking_hard_is_not_hit(speed_ramp):
    # the leader runs at 5 m/s, the car settles behind it, then the leader brakes at full friction to a stop
    log, gaps, leader_v = follow_run(Leader(20.0, lambda t: 5.0 if t < 25.0 else 0.0), speed_ramp,
                                     max_time_s=45.0)
    v = log.array("v")
    t = log.array("time_s")
    assert v[(t > 20.0) & (t < 25.0)].mean() > 4.5       # it was following at speed
    assert leader_v[-1] == 0.0
    assert gaps.min() >= GAP_M - 0.05
    assert v[-10:].max() <= _core.STANDSTILL_MPS


def test_the_vehicle_moving_away_releases_the_car():
    rules = TrafficRules(RuleParams(follow_standstill_gap_m=2.5, follow_headway_s=1.5))
    decel = 0.8 * MU * _core.GRAVITY_MPS2
    stopped = rules.follow_speed(2.5, 0.0, 0.0, decel, DT, MU * _core.GRAVITY_MPS2)
    assert stopped == 0.0
    assert rules.follow_speed(2.5, 3.0, 0.0, decel, DT, MU * _core.GRAVITY_MPS2) > _core.CREEP_SPEED_MPS  # drives off
    # oncoming vehicles count as standing; a vehicle seen without a distance stops the car
    assert rules.follow_speed(10.0, -4.0, 2.0, decel, DT) == rules.follow_speed(10.0, 0.0, 2.0, decel, DT)
    assert rules.follow_speed(math.inf, 3.0, 2.0, decel, DT) == 0.0
    limits = rules.limits(0.0, EventFlags(vehicle_ahead=True, vehicle_ahead_distance_m=30.0), 0.0, 3.0, 3.0,
                          decel, DT, MU * _core.GRAVITY_MPS2)
    assert [lim.reason for lim in limits] == ["vehicle_ahead"]
    # the limit v stops within the room minus the headway at v itself (the discrete stop law of the stop rules)
    v_lim = limits[0].v_mps
    assert v_lim == pytest.approx(_core.stop_speed_from(30.0 - 2.5 - 1.5 * v_lim, 3.0, decel, DT), rel=1e-9)
    assert rules.follow_speed(30.0, 0.0, 3.0, decel, DT) < _core.stop_speed_from(27.5, 3.0, decel, DT)
