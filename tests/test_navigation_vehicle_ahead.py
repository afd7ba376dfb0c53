"""Navigation: other vehicles in the corridor of the path ahead (car following's input)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.control import synthetic as sy
from cosim.navigation import CarGeometry, SensorSuite
from cosim.navigation.suite import vehicle_ahead
from cosim.scenario import scenario_from_dict
from cosim.traffic.sumo_frames import footprints_from_front
from cosim.world.grid import OccupancyGrid
from cosim.world.state import TrafficSnapshot, VehicleState

CAR = CarGeometry()
FRONT = CAR.front_offset_m
RES = 0.1
SPACING = 0.05
TOL = SPACING + RES
LENGTH, WIDTH = 4.5, 1.8


def road_grid(half_size_m=70.0) -> OccupancyGrid:
    n = int(round(2 * half_size_m / RES))
    return OccupancyGrid(codes=np.ones((n, n), np.uint8), resolution_m=RES, origin_xy_m=(-half_size_m, half_size_m),
                         zone_index=np.zeros((n, n), np.uint16))


GRID = road_grid()


def snapshot(*vehicles):
    """vehicles: (rear-centre x, y, heading rad, speed m/s)."""
    xy = np.array([(x + LENGTH * math.cos(h), y + LENGTH * math.sin(h)) for x, y, h, _ in vehicles]).reshape(-1, 2)
    heading = np.array([v[2] for v in vehicles], float)
    n = len(vehicles)
    feet = footprints_from_front(xy, heading, np.full(n, LENGTH), np.full(n, WIDTH)) if n else np.zeros((0, 4, 2))
    return TrafficSnapshot(vehicle_ids=tuple(f"v{i}" for i in range(n)), vehicle_footprints=feet,
                           vehicle_speed=np.array([v[3] for v in vehicles], float))


def flags_of(path, snap, pose=(0.0, 0.0, 0.0), sensors=None):
    sc = scenario_from_dict({"sensors": sensors or {}})
    suite = SensorSuite(GRID, sc, path)
    return suite.measure(0, VehicleState(*pose, v=3.0, energy_J=1e6), snap).flags


STRAIGHT = sy.straight_path(120.0, start_xy=(-20.0, 0.0))


def test_a_vehicle_on_the_path_ahead_is_reported_with_its_distance_and_speed():
    f = flags_of(STRAIGHT, snapshot((18.0, 0.0, 0.0, 4.0)))
    assert f.vehicle_ahead
    assert f.vehicle_ahead_distance_m == pytest.approx(18.0 - FRONT, abs=TOL)
    assert f.vehicle_ahead_speed_mps == pytest.approx(4.0)
    # slightly off-centre in the lane and angled: still in the corridor, speed projected on the path
    f = flags_of(STRAIGHT, snapshot((18.0, 0.9, math.radians(30.0), 4.0)))
    assert f.vehicle_ahead and f.vehicle_ahead_speed_mps == pytest.approx(4.0 * math.cos(math.radians(30.0)))
    # coming towards the car: its front (now nearest) counts, the speed is negative
    f = flags_of(STRAIGHT, snapshot((18.0 + LENGTH, 0.0, math.pi, 5.0)))
    assert f.vehicle_ahead_distance_m == pytest.approx(18.0 - FRONT, abs=TOL)
    assert f.vehicle_ahead_speed_mps == pytest.approx(-5.0)


def test_the_nearest_of_several_vehicles_ahead_counts():
    f = flags_of(STRAIGHT, snapshot((30.0, 0.0, 0.0, 1.0), (12.0, 0.3, 0.0, 2.0), (6.0, 3.3, 0.0, 0.0)))
    assert f.vehicle_ahead_distance_m == pytest.approx(12.0 - FRONT, abs=TOL)
    assert f.vehicle_ahead_speed_mps == pytest.approx(2.0)
    # all of those in the corridor, nearest first (the one at y = 3.3 is beside it)
    assert [d for d, _ in f.vehicles_ahead] == pytest.approx([12.0 - FRONT, 30.0 - FRONT], abs=TOL)
    assert [v for _, v in f.vehicles_ahead] == pytest.approx([2.0, 1.0])


def test_a_vehicle_beside_the_path_behind_the_car_or_beyond_the_range_is_not_ahead():
    half_corridor = 0.5 * CAR.width_m + scenario_from_dict({}).sensors.vehicle_corridor_margin_m
    # the other lane (3.2 m to the left) and just outside the corridor on the right
    assert not flags_of(STRAIGHT, snapshot((10.0, 3.2, 0.0, 4.0))).vehicle_ahead
    edge_y = -(half_corridor + 0.5 * WIDTH + 0.1)
    assert not flags_of(STRAIGHT, snapshot((10.0, edge_y, 0.0, 4.0))).vehicle_ahead
    assert flags_of(STRAIGHT, snapshot((10.0, edge_y + 0.2, 0.0, 4.0))).vehicle_ahead
    # behind the car, even touching its rear bumper
    assert not flags_of(STRAIGHT, snapshot((-15.0, 0.0, 0.0, 4.0))).vehicle_ahead
    assert not flags_of(STRAIGHT, snapshot((-CAR.rear_overhang_m - LENGTH - 0.05, 0.0, 0.0, 4.0))).vehicle_ahead
    # beyond vehicle_range_m from the front (40 m), and within a longer range
    far = snapshot((FRONT + 41.0, 0.0, 0.0, 4.0))
    assert not flags_of(STRAIGHT, far).vehicle_ahead
    assert flags_of(STRAIGHT, far, sensors={"vehicle_range_m": 45.0}).vehicle_ahead
    # no vehicles: nothing
    f = flags_of(STRAIGHT, TrafficSnapshot())
    assert not f.vehicle_ahead and f.vehicle_ahead_distance_m == math.inf


def test_in_a_curve_the_distance_is_along_the_path_and_the_road_beside_does_not_count():
    radius = 20.0
    path = sy.path_from_pieces([sy.line(5.0), sy.arc(radius, math.pi)], start_xy=(-5.0, 0.0))
    s_rear = 30.0                                   # 25 m into the arc
    k = int(round(s_rear / SPACING))
    x, y, h = path.xy[k, 0], path.xy[k, 1], path.heading[k]
    f = flags_of(path, snapshot((x, y, h, 3.0)))
    assert f.vehicle_ahead
    # the rear corners lie a little behind the rear centre along the arc (width^2 / 8R)
    assert f.vehicle_ahead_distance_m == pytest.approx(s_rear - 5.0 - FRONT, abs=TOL + WIDTH ** 2 / (8 * radius))
    assert f.vehicle_ahead_speed_mps == pytest.approx(3.0, abs=0.01)
    # the same vehicle in the outer lane, 3.2 m to the right of the path: a lidar would see it, it is not ahead
    nx, ny = math.sin(h), -math.cos(h)
    assert not flags_of(path, snapshot((x + 3.2 * nx, y + 3.2 * ny, h, 3.0))).vehicle_ahead


def test_progress_follows_the_car_across_ticks():
    sc = scenario_from_dict({})
    suite = SensorSuite(GRID, sc, STRAIGHT)
    lead = snapshot((40.0, 0.0, 0.0, 0.0))
    for tick, x in enumerate(np.arange(0.0, 30.0, 0.5)):
        f = suite.measure(tick, VehicleState(float(x), 0.0, 0.0, v=5.0, energy_J=1e6),
                          lead if tick % 7 == 0 else TrafficSnapshot()).flags
        if tick % 7 == 0:
            assert f.vehicle_ahead_distance_m == pytest.approx(40.0 - x - FRONT, abs=TOL)
    # once the car has passed it (overtaken on the other lane), a vehicle is behind and not ahead
    f = suite.measure(tick + 1, VehicleState(52.0, 0.0, 0.0, v=5.0, energy_J=1e6), lead).flags
    assert not f.vehicle_ahead


def test_vehicle_ahead_function_directly():
    feet = footprints_from_front(np.array([[20.0, 0.0]]), np.array([0.0]), np.array([LENGTH]), np.array([WIDTH]))
    k = int(round(25.0 / SPACING))                  # the car's reference point at x = 5
    d, v = vehicle_ahead(STRAIGHT.xy, STRAIGHT.s_m, STRAIGHT.heading, k, FRONT, feet, np.array([2.0]), 40.0, 1.1)
    assert d == pytest.approx(20.0 - LENGTH - 5.0 - FRONT, abs=SPACING)
    assert v == pytest.approx(2.0)
    assert vehicle_ahead(STRAIGHT.xy, STRAIGHT.s_m, STRAIGHT.heading, k, FRONT, np.zeros((0, 4, 2)), np.zeros(0),
                         40.0, 1.1) == (math.inf, 0.0)


def test_the_ego_in_the_snapshot_is_not_ahead_and_the_others_keep_their_speeds():
    both = snapshot((0.0 - CAR.rear_overhang_m, 0.0, 0.0, 9.0), (15.0, 0.0, 0.0, 2.5))
    both = TrafficSnapshot(vehicle_ids=("ego", "v1"), vehicle_footprints=both.vehicle_footprints,
                           vehicle_speed=both.vehicle_speed)
    f = flags_of(STRAIGHT, both)
    assert f.vehicle_ahead_distance_m == pytest.approx(15.0 - FRONT, abs=TOL)
    assert f.vehicle_ahead_speed_mps == pytest.approx(2.5)


def test_the_vehicle_ahead_fields_cross_the_bus():
    from cosim.bus import messages  # noqa: F401  (registers the message types)
    from cosim.bus.codec import decode, encode, schema_version
    from cosim.world.state import EventFlags

    f = EventFlags(vehicle_ahead=True, vehicle_ahead_distance_m=12.25, vehicle_ahead_speed_mps=-1.5,
                   vehicles_ahead=((12.25, -1.5), (30.0, 4.0)))
    back = decode(encode(f))
    assert back == f and type(back) is EventFlags
    assert decode(encode(EventFlags())).vehicle_ahead_distance_m == math.inf
    assert schema_version(EventFlags) == 4


def test_a_fast_vehicle_alongside_does_not_hide_a_standing_one_just_ahead():
    """Heavy traffic (issue 13, item 8): a car standing 0.88 m ahead, another passing alongside at 8 m/s.

    The passing one touches the corridor beside the car (distance 0, nearest); its speed alone would let
    the car start (8.1^2 / (2 mu g) = 4.8 m of room beyond a 2.5 m gap). Every vehicle in the corridor
    binds the car, so it must stay where it is.
    """
    from cosim.control import Controller
    from cosim.world.state import Estimate

    sc = scenario_from_dict({})
    half_corridor = 0.5 * CAR.width_m + sc.sensors.vehicle_corridor_margin_m
    standing = (FRONT + 0.88, 0.0, 0.0, 0.0)
    # passing on the left, its right side 0.1 m inside the corridor, its rear beside the car's rear axle
    passing = (-1.0, half_corridor - 0.1 + 0.5 * WIDTH, 0.0, 8.13)
    car = (0.0, 0.0, 0.0)
    suite = SensorSuite(GRID, sc, STRAIGHT)
    flags = suite.measure(0, VehicleState(*car, v=0.0, energy_J=1e6), snapshot(standing, passing)).flags
    assert flags.vehicle_ahead and flags.vehicle_ahead_distance_m == pytest.approx(0.0)   # the passing one
    assert sorted(round(d, 1) for d, _ in flags.vehicles_ahead) == [0.0, 0.9]
    ctrl = Controller("avatar", STRAIGHT, sc.vehicle, sc.controller, 0.1, stp=0.02)
    for k in range(20):
        cmd = ctrl.step(k * 0.1, Estimate(*car), flags, 0.0, 0.0, 0.7)
        assert cmd.v_cmd == 0.0 and cmd.reason == "vehicle_ahead"
