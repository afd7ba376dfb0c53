"""Control with the real sensor suite on the campus map: flags as navigation raises them.

Guards the contract between the parts: flag distances are from the car's
front to the zone, and the controller stops before a red light's zone.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from cosim.control import KinematicCar, make_controller
from cosim.world.codes import Code
from cosim.world.state import Estimate, TrafficSnapshot, VehicleState


@pytest.fixture(scope="module")
def campus():
    guidance = pytest.importorskip("cosim.guidance")
    navigation = pytest.importorskip("cosim.navigation")
    from cosim.scenario import load_scenario, resolve_map_dir, scenario_folder
    from cosim.world.grid import OccupancyGrid

    sc = load_scenario("campus_lights_stops")
    grid = OccupancyGrid.load(resolve_map_dir(sc, scenario_folder("campus_lights_stops")))
    path = guidance.plan_route(grid, np.asarray(sc.route.checkpoints, float),
                               sc.route.start_heading_rad, sc.route.end_heading_rad,
                               sc.planner, sc.vehicle).path
    return sc, grid, path, navigation


def drive_to_the_light(campus, mu, camera_range_m):
    sc, grid, path, navigation = campus
    sc = dataclasses.replace(sc, sensors=dataclasses.replace(
        sc.sensors, camera=dataclasses.replace(sc.sensors.camera, range_m=camera_range_m)))
    suite = navigation.SensorSuite(grid, sc, path)
    ctrl = make_controller(sc, path, stp=0.06)
    car = KinematicCar.on_path_start(path, vehicle=sc.vehicle, speed_ramp=True)
    front_m = sc.vehicle.front_offset_m
    light_offset = 100          # seed light cycle shifted so the car meets the light red
    rows = []
    for tick in range(400):
        state = VehicleState(x=car.x, y=car.y, theta=car.theta, phi=car.phi, v=car.v, energy_J=1e6)
        reading = suite.measure(tick + light_offset, state, TrafficSnapshot(time_s=tick * 0.1))
        red = navigation.seed_light_colour(tick + light_offset) != "g"
        cmd = ctrl.step(tick * 0.1, Estimate(x=car.x, y=car.y, theta=car.theta), reading.flags, car.v, car.phi, mu)
        front = car.front_xy(front_m)
        heading = np.array([math.cos(car.theta), math.sin(car.theta)])
        codes = grid.lookup(np.array([front, front + 1.0 * heading, front - 0.5 * heading]))
        rows.append((red, cmd.reason, car.v, *(c == Code.TRAFFIC_LIGHT for c in codes)))
        car.step(cmd.v_cmd, cmd.steer_rate_cmd, mu)
    return car, rows


@pytest.mark.parametrize("mu, camera_range_m", [(0.7, 3.0), (0.5, 10.0)], ids=["dry-3m", "wet-10m"])
def test_red_light_seen_by_the_camera_stops_the_car_before_the_zone(campus, mu, camera_range_m):
    """Dry with the seed's 3 m camera, wet with a 10 m one: the stop is before the zone, within 1 m."""
    assert np.any(campus[1].lookup(campus[2].xy) == Code.TRAFFIC_LIGHT), "the campus route crosses a light zone"
    car, rows = drive_to_the_light(campus, mu, camera_range_m)
    standing = [r for r in rows if r[1] == "red_light" and r[2] == 0.0]
    assert len(standing) >= 20
    assert all(not r[3] and r[4] for r in standing)       # front outside, zone within 1 m ahead
    assert not any(r[0] and r[3] for r in rows)           # never in the zone while red
    assert car.x > 130 and car.v > 0                       # went on green, past the light


def test_wet_road_with_the_seed_camera_cannot_stop_in_time_but_does_not_run_the_red(campus):
    """3 m of camera is less than the wet stopping distance at 20 km/h (3.15 m): the car stops just inside."""
    car, rows = drive_to_the_light(campus, 0.5, 3.0)
    standing = [r for r in rows if r[1] == "red_light" and r[2] == 0.0]
    assert len(standing) >= 20
    assert any(r[3] for r in standing)                     # the front did get into the zone
    assert all(not r[5] for r in standing)                 # but stands at most 0.5 m inside it, until green
    assert car.x > 130 and car.v > 0
