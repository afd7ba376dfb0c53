"""The pure rules of one tick: friction at a time, the zone in front of the car, the end conditions, the log row."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from cosim.navigation import SensorReadings
from cosim.report.runlog import COLUMNS, LogRow
from cosim.scenario import EventsConfig, WetRoadEvent, load_scenario
from cosim.tick_rules import (CAR_LOST_CONTACT_TICKS, GOAL_TOLERANCE_M, EndRules, FrontZone, TickRecord,
                              front_zone, log_row, mu_at)
from cosim.world.codes import Code
from cosim.world.grid import OccupancyGrid
from cosim.world.state import ControlCommand, Estimate, EventFlags, VehicleState


def test_friction_is_the_last_wet_event_covering_the_time_else_dry():
    sc = load_scenario("track_basic")
    sc = dataclasses.replace(sc, events=EventsConfig(dry_mu=0.7, wet_road=[
        WetRoadEvent(start_time_s=2.0, end_time_s=5.0, mu=0.5),
        WetRoadEvent(start_time_s=4.0, end_time_s=6.0, mu=0.3)]))
    assert mu_at(sc, 0.0) == 0.7
    assert mu_at(sc, 2.0) == 0.5          # the start is inside
    assert mu_at(sc, 4.5) == 0.3          # both cover it: the later event wins
    assert mu_at(sc, 5.0) == 0.3          # the first one's end is outside
    assert mu_at(sc, 6.0) == 0.7


# a 10 x 10 grid of 1 m cells, cell centres at integers, origin (0, 0) top left: row r is y = -r
LIGHT_ZONE, STOP_ZONE = 1, 2


@pytest.fixture
def grid():
    codes = np.full((10, 10), Code.ROAD, np.uint8)
    zone_index = np.zeros((10, 10), np.uint16)
    codes[5, 6] = Code.TRAFFIC_LIGHT
    zone_index[5, 6] = LIGHT_ZONE
    codes[5, 8] = Code.STOP_SIGN
    zone_index[5, 8] = STOP_ZONE
    return OccupancyGrid(codes=codes, resolution_m=1.0, origin_xy_m=(0.0, 0.0), zone_index=zone_index)


def test_the_front_point_is_ahead_of_the_rear_axle(grid):
    car = VehicleState(x=4.0, y=-5.0, theta=0.0)
    assert front_zone(grid, car, 2.0, frozenset({LIGHT_ZONE}), {LIGHT_ZONE: "g"}, 0) == \
        FrontZone(LIGHT_ZONE, int(Code.TRAFFIC_LIGHT), "g")
    assert front_zone(grid, car, 4.0, frozenset({STOP_ZONE}), {}, 0) == FrontZone(STOP_ZONE, int(Code.STOP_SIGN), "")
    facing_back = VehicleState(x=8.0, y=-5.0, theta=math.pi)
    assert front_zone(grid, facing_back, 2.0, frozenset({LIGHT_ZONE}), {LIGHT_ZONE: "r"}, 0).light == "r"


def test_a_zone_off_the_route_is_not_the_cars(grid):
    car = VehicleState(x=4.0, y=-5.0, theta=0.0)
    assert front_zone(grid, car, 2.0, frozenset({STOP_ZONE}), {LIGHT_ZONE: "g"}, 0) == \
        FrontZone(0, int(Code.TRAFFIC_LIGHT), "")


def test_a_light_without_sumo_follows_the_seeds_cycle(grid):
    car = VehicleState(x=4.0, y=-5.0, theta=0.0)
    route = frozenset({LIGHT_ZONE})
    assert front_zone(grid, car, 2.0, route, {}, 0).light == "r"      # the seed's cycle starts red
    assert front_zone(grid, car, 2.0, route, {}, 150).light == "g"


def test_off_the_grid_is_off_road(grid):
    car = VehicleState(x=8.0, y=-5.0, theta=0.0)
    assert front_zone(grid, car, 3.0, frozenset({LIGHT_ZONE}), {}, 0) == FrontZone(0, int(Code.OFF_ROAD), "")


def _state(x=0.0, y=0.0, v=1.0, energy_J=1e5):
    return VehicleState(x=x, y=y, theta=0.0, v=v, energy_J=energy_J)


def test_end_conditions_in_order():
    rules = EndRules(dt_s=0.1, end_time_s=10.0)
    end = np.array([100.0, 0.0])
    assert rules.end_reason(5, False, _state(), end, 0) is None
    assert rules.end_reason(5, True, _state(x=100.0 - GOAL_TOLERANCE_M), end, 0) == "goal"
    assert rules.end_reason(5, True, _state(x=90.0), end, 0) == "stopped_short_of_goal"
    assert rules.end_reason(5, False, _state(v=0.0, energy_J=0.0), end, 0) == "energy"
    assert rules.end_reason(5, False, _state(v=0.5, energy_J=0.0), end, 0) is None  # still rolling
    assert rules.end_reason(5, False, _state(), end, CAR_LOST_CONTACT_TICKS) == "car_lost"
    assert rules.end_reason(5, False, _state(), end, CAR_LOST_CONTACT_TICKS - 1) is None
    assert rules.end_reason(99, False, _state(), end, 0) == "end_time"    # (99 + 1) * 0.1 s = 10 s
    assert rules.end_reason(98, False, _state(), end, 0) is None
    # the goal is checked first: control done on the last tick is a goal, not the end of time
    assert rules.end_reason(99, True, _state(x=100.0), end, CAR_LOST_CONTACT_TICKS) == "goal"


def test_benchmark_options_keep_a_lost_car_going_and_cap_the_ticks():
    rules = EndRules(dt_s=0.1, end_time_s=10.0, stop_when_lost=False, max_ticks=20)
    end = np.array([100.0, 0.0])
    assert rules.end_reason(5, False, _state(), end, CAR_LOST_CONTACT_TICKS) is None
    assert rules.end_reason(19, False, _state(), end, 0) == "max_ticks"


def test_the_log_row_names_every_value_by_its_column():
    flags = EventFlags(red_light=True, vehicle_ahead=True, vehicle_ahead_distance_m=12.5)
    readings = SensorReadings(tick=7, time_s=0.7, gps_xy=np.array([1.25, -2.5]), gps_time_s=0.7, compass_rad=0.1,
                              odometry_increment_m=0.2, visual_heading_increment_rad=0.0, energy_J=5e4,
                              speed_mps=2.0, flags=flags, collisions=1, contact_ticks=3)
    est = Estimate(x=1.0, y=-2.0, theta=0.25, covariance=np.diag([0.1, 0.2, 0.3]), speed_cap_mps=4.0)
    cmd = ControlCommand(v_cmd=3.0, steer_rate_cmd=-0.1, reason="red_light", done=False)
    sensed = VehicleState(x=1.5, y=-2.25, theta=0.5, phi=0.05, v=2.0, a=0.5, energy_J=5e4, power_W=900.0)
    row = log_row(TickRecord(7, 0.7, sensed, readings, est, cmd, 0.5, FrontZone(3, int(Code.TRAFFIC_LIGHT), "r"),
                             4, 2, "kidnap;replan"))
    assert isinstance(row, LogRow) and row._fields == COLUMNS
    assert (row.tick, row.time_s, row.x_m, row.theta_rad, row.energy_J) == (7, 0.7, 1.5, 0.5, 5e4)
    assert (row.est_x_m, row.cov_yy, row.speed_cap_mps, row.v_cmd_mps, row.mu) == (1.0, 0.2, 4.0, 3.0, 0.5)
    assert (row.gps_fix, row.gps_x_m, row.gps_y_m) == (1, 1.25, -2.5)
    assert (row.red_light, row.stop_sign, row.vehicle_ahead, row.vehicle_ahead_distance_m) == (1, 0, 1, 12.5)
    assert (row.collisions, row.contact_ticks, row.front_zone, row.front_code) == (1, 3, 3, int(Code.TRAFFIC_LIGHT))
    assert (row.n_vehicles, row.n_persons, row.reason, row.front_light, row.event) == \
        (4, 2, "red_light", "r", "kidnap;replan")
    # the writer formats floats with repr and integers with str: the types must be exactly float and int
    assert type(row.x_m) is float and type(row.done) is int
    no_fix = log_row(TickRecord(7, 0.7, sensed, dataclasses.replace(readings, gps_xy=None), est, cmd, 0.5,
                                FrontZone(0, int(Code.ROAD), ""), 0, 0, ""))
    assert no_fix.gps_fix == 0 and math.isnan(no_fix.gps_x_m) and math.isnan(no_fix.gps_y_m)


def test_wait_watch_times_waits_and_declares_a_block():
    from cosim.tick_rules import BLOCKED_END_S, BLOCKED_LOG_S, WaitWatch

    w = WaitWatch(dt_s=0.1)
    for _ in range(30):
        assert w.update(0.0, "yield", "") is None
    assert w.update(2.0, "cruise", "") is None and w.longest_wait_s == pytest.approx(3.0)
    assert w.longest_wait_reason == "yield"
    assert w.update(0.0, "red_light", "") is None and w.wait_s == 0.0       # a red light is no road user
    out = [w.update(0.0, "vehicle_ahead", "car7") for _ in range(int(BLOCKED_END_S / 0.1))]
    hits = [(i, o) for i, o in enumerate(out) if o is not None]
    assert hits[0] == (int(round(BLOCKED_LOG_S / 0.1)) - 1, ("blocked", "car7"))
    assert hits[-1] == (len(out) - 1, ("blocked_end", "car7"))
    assert len(hits) == 2
    w2 = WaitWatch(dt_s=0.1)
    for i in range(150):   # the leader drives off and another stands: the count starts again
        w2.update(0.0, "vehicle_ahead", "a" if i < 100 else "b")
    assert w2.behind_leader == "b" and w2.behind_s == pytest.approx(5.0)
