"""Control: traffic rules and events on the kinematic car, flags synthesised from geometry.

A zone is an interval [start, end] of arc length along a straight path on the
x axis; the sensors' distance is from the car's front (L + front overhang ahead
of the rear axle) to the zone's near edge, 0 inside, and a zone is seen within
SENSOR_RANGE_M.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from cosim.control import Controller, KinematicCar
from cosim.control import _core, synthetic as sy
from cosim.control.closed_loop import run_closed_loop
from cosim.scenario import Scenario
from cosim.world.state import EventFlags

SC = Scenario()
FRONT_M = SC.vehicle.front_offset_m
SENSOR_RANGE_M = 12.0
V_MAX = SC.vehicle.max_speed_mps


def front_s(car) -> float:
    return car.x + FRONT_M          # straight path along +x from the origin


def zone_distance(car, start_m, end_m, sensor_range_m=SENSOR_RANGE_M):
    """(seen, distance from the front to the zone; 0 inside)."""
    f = front_s(car)
    if f > end_m:
        return False, math.inf
    d = max(start_m - f, 0.0)
    return d <= sensor_range_m, d


def make(path_len=80.0, speed_ramp=False, **cfg):
    sc = dataclasses.replace(SC, controller=dataclasses.replace(SC.controller, **cfg)) if cfg else SC
    path = sy.straight_path(path_len)
    ctrl = Controller("avatar", path, sc.vehicle, sc.controller, 0.1, stp=0.02)
    car = KinematicCar.on_path_start(path, speed_ramp=speed_ramp)
    return ctrl, car


#: both car models: speed held over the tick (seed) and ramping within it (like the vehicle FMU)
CARS = pytest.mark.parametrize("speed_ramp", [False, True], ids=["held", "ramp"])


# ----------------------------------------------------------------------------- red light
def red_light_run(mu, green_at_s=20.0, zone=(40.0, 44.0), speed_ramp=False):
    ctrl, car = make(speed_ramp=speed_ramp)

    def flags(t, car, ctrl):
        seen, d = zone_distance(car, *zone)
        red = t < green_at_s
        return EventFlags(red_light=seen and red, red_light_distance_m=d if seen else math.inf)

    log = run_closed_loop(ctrl, car, flags_fn=flags, mu_fn=lambda t: mu, max_time_s=60)
    return log, zone


@CARS
@pytest.mark.parametrize("mu", [0.7, 0.5])
def test_red_light_stops_within_1m_before_the_zone_and_goes_on_green(mu, speed_ramp):
    log, (z0, z1) = red_light_run(mu, speed_ramp=speed_ramp)
    t = log.array("time_s")
    front = log.array("x") + FRONT_M
    v = log.array("v")
    stopped = (t > 10) & (t < 20)
    assert np.all(v[stopped] == 0.0)                      # waits while red
    gap = z0 - front[stopped]
    assert np.all((gap >= 0.0) & (gap <= 1.0)), gap.min()  # stopped 0..1 m before the zone
    assert np.all(front[t < 20] < z0)                      # never entered on red
    assert {"red_light"} <= set(np.array(log.reason)[t < 20])
    assert log.done and front[-1] > z1                     # went on green, reached the goal


def test_wet_road_brakes_earlier_and_longer():
    def braking(mu):
        log, (z0, _) = red_light_run(mu)
        v = log.array("v")
        x = log.array("x")
        i_peak = int(np.argmax(v))
        i_stop = i_peak + int(np.argmax(v[i_peak:] == 0.0))
        i_brake = i_peak + int(np.argmax(np.diff(v[i_peak:]) < -1e-9))
        return x[i_stop] - x[i_brake], v[i_brake], (x[i_stop] + FRONT_M)

    dry_dist, v_dry, dry_stop = braking(0.7)
    wet_dist, v_wet, wet_stop = braking(0.5)
    assert v_dry == pytest.approx(v_wet) == pytest.approx(V_MAX)
    assert wet_dist > 1.3 * dry_dist
    # planned braking at brake_planning_fraction*mu*g: about v^2/(2 a) long
    a_wet = SC.controller.brake_planning_fraction * 0.5 * _core.GRAVITY_MPS2
    assert wet_dist == pytest.approx(V_MAX ** 2 / (2 * a_wet), rel=0.15)
    assert abs(wet_stop - dry_stop) < 0.3


def test_red_light_seen_too_late_brakes_hard_and_red_in_the_zone_means_clear_it():
    ctrl, car = make()
    for _ in range(40):
        cmd = ctrl.step(0.0, _est(car), EventFlags(), car.v, car.phi, 0.7)
        car.step(cmd.v_cmd, cmd.steer_rate_cmd)
    assert car.v == pytest.approx(V_MAX)
    cmd = ctrl.step(4.0, _est(car), EventFlags(red_light=True, red_light_distance_m=1.0), car.v, car.phi, 0.7)
    assert cmd.reason == "red_light"
    assert cmd.v_cmd == pytest.approx(V_MAX - 0.7 * _core.GRAVITY_MPS2 * 0.1)   # full braking, mu*g
    cmd = ctrl.step(4.1, _est(car), EventFlags(red_light=True, red_light_distance_m=0.0), car.v, car.phi, 0.7)
    assert cmd.reason == "red_light"       # was braking for it: stop as soon as possible, even inside
    ctrl.step(4.2, _est(car), EventFlags(), car.v, car.phi, 0.7)   # green
    cmd = ctrl.step(4.3, _est(car), EventFlags(red_light=True, red_light_distance_m=0.0), car.v, car.phi, 0.7)
    assert cmd.reason != "red_light"       # turned red with the front already in the zone: clear the junction


def _est(car):
    from cosim.world.state import Estimate
    return Estimate(x=car.x, y=car.y, theta=car.theta)


# ----------------------------------------------------------------------------- stop sign
def standing_runs(t, v):
    """(first, last) time of each stretch of ticks with v == 0."""
    runs, start = [], None
    for ti, vi in zip(t, v):
        if vi == 0.0 and start is None:
            start = ti
        elif vi != 0.0 and start is not None:
            runs.append((start, last))
            start = None
        last = ti
    if start is not None:
        runs.append((start, last))
    return runs


@CARS
def test_stop_sign_full_stop_of_2s_then_go_and_no_second_stop_for_the_same_sign(speed_ramp):
    ctrl, car = make(path_len=90.0, speed_ramp=speed_ramp)
    zones = [(30.0, 34.0), (60.0, 63.0)]

    def flags(t, car, ctrl):
        for z in zones:
            seen, d = zone_distance(car, *z)
            if seen:
                return EventFlags(stop_sign=True, stop_sign_distance_m=d)
        return EventFlags()

    log = run_closed_loop(ctrl, car, flags_fn=flags, max_time_s=80)
    assert log.done
    v = log.array("v")
    t = log.array("time_s")
    front = log.array("x") + FRONT_M
    runs = [r for r in standing_runs(t, v) if r[0] > 0.5 and r[1] < t[-1]]
    assert len(runs) == 2, runs                                 # one stop per sign
    for (t0, t1), (z0, _) in zip(runs, zones):
        assert 2.0 <= t1 - t0 + 0.1 <= 2.3                       # full stop held 2 s
        i = int(np.searchsorted(t, t0))
        assert 0.0 <= z0 - front[i] <= 1.0                       # before the zone
    reasons = np.array(log.reason)
    assert "stop_sign" in set(reasons)
    # after each wait the car drives through its zone without stopping again
    inside_first = (front > 30.0) & (front < 34.0)
    assert np.all(v[inside_first] > 0)


def test_stop_sign_timer_is_in_the_state():
    ctrl, car = make()

    def flags(t, car, ctrl):
        seen, d = zone_distance(car, 20.0, 23.0)
        return EventFlags(stop_sign=seen, stop_sign_distance_m=d if seen else math.inf)

    timers = []
    for k in range(200):
        f = flags(k * 0.1, car, ctrl)
        cmd = ctrl.step(k * 0.1, _est(car), f, car.v, car.phi, 0.7)
        timers.append((ctrl.state.rule_state, ctrl.state.stop_sign_timer_s))
        car.step(cmd.v_cmd, cmd.steer_rate_cmd)
    states = {s for s, _ in timers}
    assert {"stop_sign:approach", "stop_sign:waiting", "stop_sign:cleared"} <= states
    assert max(tm for _, tm in timers) == pytest.approx(2.0, abs=0.11)


# ----------------------------------------------------------------------------- person
@CARS
@pytest.mark.parametrize("mu", [0.7, 0.5])
def test_pedestrian_stepping_in_beyond_stopping_distance_is_never_touched(mu, speed_ramp):
    ctrl, car = make(speed_ramp=speed_ramp)
    v = V_MAX
    stopping = v ** 2 / (2 * mu * _core.GRAVITY_MPS2)
    state = {"at": None}
    t_leave = 14.0

    def flags(t, car, ctrl):
        if state["at"] is None and car.v >= V_MAX - 1e-9 and car.x > 15:
            state["at"] = front_s(car) + stopping + 0.2        # steps in just beyond the stopping distance
        if state["at"] is not None and t < t_leave:
            return EventFlags(person=True, person_distance_m=state["at"] - front_s(car))
        return EventFlags()

    log = run_closed_loop(ctrl, car, flags_fn=flags, mu_fn=lambda t: mu, max_time_s=60)
    assert state["at"] is not None
    front = log.array("x") + FRONT_M
    t = log.array("time_s")
    assert np.all(front[t < t_leave] < state["at"])            # no contact
    assert "person" in set(log.reason)
    assert np.all(log.array("v")[(t > t_leave - 3) & (t < t_leave)] == 0.0)   # waits until clear
    assert log.done                                            # then goes on


@CARS
def test_person_far_ahead_gets_a_planned_stop_with_margin(speed_ramp):
    ctrl, car = make(speed_ramp=speed_ramp)
    at = 45.0

    def flags(t, car, ctrl):
        d = at - front_s(car)
        return EventFlags(person=d < 20, person_distance_m=d)

    log = run_closed_loop(ctrl, car, flags_fn=flags, max_time_s=20)
    gap = at - (car.x + FRONT_M)
    assert car.v == 0.0 and SC.controller.person_margin_m - 0.1 <= gap <= SC.controller.person_margin_m + 0.3
    dv = np.diff(log.array("v"))
    planned = SC.controller.brake_planning_fraction * 0.7 * _core.GRAVITY_MPS2 * 0.1
    assert dv.min() >= -0.7 * _core.GRAVITY_MPS2 * 0.1 - 1e-9     # never beyond friction
    assert np.sum(dv < -planned - 1e-9) <= 1                      # a planned stop, not a hard one


# ----------------------------------------------------------------------------- speed, crosswalk, events
@CARS
def test_speed_never_above_the_limit_inside_a_speed_zone(speed_ramp):
    ctrl, car = make(speed_ramp=speed_ramp)
    zone = (30.0, 50.0)
    limit = 10 / 3.6

    def flags(t, car, ctrl):
        seen, d = zone_distance(car, *zone, sensor_range_m=3.0)   # seen only 3 m ahead (seed camera)
        return EventFlags(speed_limit=seen, speed_limit_mps=limit if seen else math.inf)

    log = run_closed_loop(ctrl, car, flags_fn=flags, max_time_s=60)
    front = log.array("x") + FRONT_M
    v = log.array("v")
    inside = (front >= zone[0]) & (front <= zone[1])
    assert inside.sum() > 20
    assert v[inside].max() <= limit + 1e-9
    assert v[front < zone[0] - 5].max() == pytest.approx(V_MAX)  # full speed before it
    assert "speed_limit" in set(log.reason) and log.done


@CARS
def test_crosswalk_slows_to_the_crosswalk_speed(speed_ramp):
    ctrl, car = make(speed_ramp=speed_ramp)
    zone = (35.0, 39.0)

    def flags(t, car, ctrl):
        seen, d = zone_distance(car, *zone)
        return EventFlags(crosswalk=seen, crosswalk_distance_m=d if seen else math.inf)

    log = run_closed_loop(ctrl, car, flags_fn=flags, max_time_s=60)
    front = log.array("x") + FRONT_M
    v = log.array("v")
    inside = (front >= zone[0]) & (front <= zone[1])
    assert v[inside].max() <= SC.controller.crosswalk_speed_mps + 1e-9
    assert v[inside].min() > 0.5                    # slows down, does not stop
    assert "crosswalk" in set(log.reason) and log.done


def test_inherent_collision_slows_down():
    ctrl, car = make()

    def flags(t, car, ctrl):
        return EventFlags(inherent_collision=8.0 <= t < 12.0)

    log = run_closed_loop(ctrl, car, flags_fn=flags, max_time_s=60)
    t = log.array("time_s")
    v = log.array("v")
    assert v[(t > 5) & (t < 8)].max() == pytest.approx(V_MAX)
    assert v[(t > 10) & (t < 12)].max() <= SC.controller.inherent_collision_speed_mps + 1e-9
    assert "inherent_collision" in set(log.reason) and log.done


def test_battery_empty_stops_and_ends_the_run():
    ctrl, car = make()

    def flags(t, car, ctrl):
        return EventFlags(energy_empty=t >= 5.0)

    log = run_closed_loop(ctrl, car, flags_fn=flags, max_time_s=60)
    assert log.done and log.reason[-1] == "energy_empty"
    assert log.v[-1] == 0.0 and log.end_time_s < 7.0
    assert log.remaining_m[-1] > 10


def test_end_of_path_overrides_nothing_red_light_in_the_last_2m_is_honoured():
    """Seed weakness: the end-stop 1 m/s overrode stop and person in the last 2 m."""
    ctrl, car = make(path_len=30.0)

    def flags(t, car, ctrl):
        d = 30.5 - front_s(car)
        return EventFlags(person=d > 0 and t < 25, person_distance_m=d)

    log = run_closed_loop(ctrl, car, flags_fn=flags, max_time_s=60)
    t = log.array("time_s")
    front = log.array("x") + FRONT_M
    assert np.all(front[t < 25] < 30.5)
    assert log.done and abs(car.x - 30.0) < 0.5
