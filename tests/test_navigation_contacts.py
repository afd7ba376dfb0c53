"""Contacts by kind: what the car's grown body touches, and the SUMO id of the other party."""

from __future__ import annotations

import math

import numpy as np

from cosim.navigation.footprints import CarGeometry, body_points
from cosim.navigation.grid_sensors import VEHICLE_CODE
from cosim.navigation.suite import contact_party
from cosim.scenario import VehicleConfig
from cosim.world.codes import Code
from cosim.world.state import TrafficSnapshot

CAR = CarGeometry.from_vehicle(VehicleConfig())
BODY = body_points(CAR, 0.1, 0.1)


def _box(cx: float, cy: float) -> np.ndarray:
    return np.array([[cx - 2, cy - 1], [cx + 2, cy - 1], [cx + 2, cy + 1], [cx - 2, cy + 1]], float)


def test_a_vehicle_contact_names_the_nearest_vehicle_and_wins_over_the_road_edge():
    codes = np.ones(len(BODY), np.uint8)
    front = BODY[:, 0] > BODY[:, 0].max() - 0.05
    codes[front] = VEHICLE_CODE
    codes[:3] = Code.OFF_ROAD
    snap = TrafficSnapshot(vehicle_ids=("far", "near"), vehicle_footprints=np.stack([_box(40.0, 0.0), _box(15.0, 0.0)]),
                           vehicle_speed=np.zeros(2))
    # the car at (10, 0) heading east: its front is at 12.8 m, the near vehicle's rear at 13 m
    assert contact_party(codes, BODY, 10.0, 0.0, 0.0, snap) == ("vehicle", "near")


def test_a_person_contact_names_the_person_in_the_world_frame():
    codes = np.ones(len(BODY), np.uint8)
    left = BODY[:, 1] > BODY[:, 1].max() - 0.05
    codes[left] = Code.PERSON
    # the car heading north: its left side is to the west
    snap = TrafficSnapshot(person_ids=("east", "west"), persons_xy=np.array([[11.5, 1.0], [8.5, 1.0]]))
    assert contact_party(codes, BODY, 10.0, 0.0, math.pi / 2, snap) == ("person", "west")


def test_off_road_alone_is_the_road_edge():
    codes = np.ones(len(BODY), np.uint8)
    codes[5] = Code.OFF_ROAD
    assert contact_party(codes, BODY, 0.0, 0.0, 0.0, TrafficSnapshot()) == ("road_edge", "")
