"""The fast paths of the closed loop compute exactly what the plain versions compute."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.navigation import GridSampler
from cosim.world.dynamic import paint_dynamic_layer
from cosim.world.grid import OccupancyGrid
from cosim.world.state import TrafficSnapshot, wrap_angle


def _same_float(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or (a == b and math.copysign(1.0, a) == math.copysign(1.0, b))


def test_wrap_angle_float_path_is_its_array_path_to_the_bit():
    """Random angles, multiples of pi and their neighbours, signed zeros, huge values, inf and nan."""
    rng = np.random.default_rng(3)
    multiples = np.array([k * math.pi for k in range(-9, 10)])
    values = np.concatenate([rng.uniform(-40.0, 40.0, 20000), multiples, np.nextafter(multiples, 100.0),
                             np.nextafter(multiples, -100.0),
                             [0.0, -0.0, 1e-17, -1e-17, 1e300, -1e300, math.inf, -math.inf, math.nan]])
    with np.errstate(invalid="ignore"):
        array_path = wrap_angle(values)
        bad = [v for v, w in zip(values.tolist(), array_path.tolist()) if not _same_float(wrap_angle(v), w)]
    assert bad == []
    assert wrap_angle(-math.pi) == math.pi and wrap_angle(3 * math.pi) == math.pi


def _grid_with_zones(rng) -> OccupancyGrid:
    return OccupancyGrid(codes=rng.integers(0, 8, (90, 130)).astype(np.uint8), resolution_m=0.2,
                         origin_xy_m=(-4.0, 11.0), zone_index=rng.integers(0, 5, (90, 130)).astype(np.uint16))


@pytest.mark.parametrize("pose", [(3.0, 2.0, 0.4), (-3.5, 10.5, -2.9), (30.0, -9.0, 1.57), (500.0, 0.0, 0.0)])
def test_sampler_codes_and_zones_match_lookup_and_zone_at(pose):
    """One compiled pass gives what OccupancyGrid.lookup / zone_at give at the same world points (and off the grid)."""
    rng = np.random.default_rng(1)
    g = _grid_with_zones(rng)
    pts = rng.uniform(-8.0, 8.0, (700, 2))
    s = GridSampler(g, {"a": pts[:300], "b": pts[300:]})
    codes, idx, zones = s.sample_with_zones(*pose)
    world = np.concatenate([s.world_points("a", *pose), s.world_points("b", *pose)])
    assert np.array_equal(codes, g.lookup(world))
    assert np.array_equal(zones, g.zone_at(world))
    assert np.array_equal(s.zones(idx), zones)
    assert np.array_equal(s.sample(*pose)[0], codes) and np.array_equal(s.flat_indices(*pose), idx)


def test_sampler_paints_the_dynamic_layer_in_its_window_only():
    """With persons: the window-painted codes equal the codes looked up in a whole-grid dynamic layer."""
    rng = np.random.default_rng(2)
    g = OccupancyGrid(codes=np.ones((90, 130), np.uint8), resolution_m=0.2, origin_xy_m=(-4.0, 11.0))
    pts = rng.uniform(-6.0, 6.0, (800, 2))
    s = GridSampler(g, {"a": pts})
    pose = (8.0, 3.0, 0.7)
    snap = TrafficSnapshot(persons_xy=np.array([[9.0, 4.0], [6.5, 1.0], [40.0, 40.0]]))
    codes, _, _ = s.sample_with_zones(*pose, paint=lambda window: paint_dynamic_layer(window, snap))
    whole = paint_dynamic_layer(g, snap)
    assert np.array_equal(codes, g.lookup(s.world_points("a", *pose), layer=whole))
    assert not np.array_equal(codes, s.sample(*pose)[0])  # the persons are in view


def test_only_objects_near_the_window_are_painted_and_the_layer_is_the_same():
    """Many persons and (overlapping, rotated) vehicles around a window: painting the near ones gives the same cells."""
    from cosim.navigation.grid_sensors import VEHICLE_CODE
    from cosim.navigation.suite import objects_near

    rng = np.random.default_rng(4)
    g = OccupancyGrid(codes=np.ones((60, 80), np.uint8), resolution_m=0.25, origin_xy_m=(5.0, 20.0))
    box = np.array([[-2.0, -0.9], [2.0, -0.9], [2.0, 0.9], [-2.0, 0.9]])
    for trial in range(30):
        centres = rng.uniform((-10.0, -10.0), (40.0, 35.0), (40, 2))
        angles = rng.uniform(-math.pi, math.pi, 40)
        c, s = np.cos(angles)[:, None], np.sin(angles)[:, None]
        feet = np.stack([centres[:, :1] + c * box[:, 0] - s * box[:, 1],
                         centres[:, 1:] + s * box[:, 0] + c * box[:, 1]], axis=-1)
        snap = TrafficSnapshot(persons_xy=rng.uniform((-5.0, -10.0), (35.0, 30.0), (40, 2)), vehicle_footprints=feet)
        near = objects_near(snap, g)
        assert len(near.vehicle_footprints) < 40 and len(near.persons_xy) < 40
        assert np.array_equal(paint_dynamic_layer(g, near, vehicle_code=VEHICLE_CODE),
                              paint_dynamic_layer(g, snap, vehicle_code=VEHICLE_CODE)), trial
