"""The sensors hold a window of the grid around the car: the same readings as the whole grid, a fraction of its cells."""

from __future__ import annotations

import numpy as np

from cosim.navigation import SensorSuite
from cosim.scenario import Scenario
from cosim.world.codes import Code
from cosim.world.dynamic import paint_dynamic_layer
from cosim.world.grid import OccupancyGrid
from cosim.world.state import TrafficSnapshot

from sumo_helpers import write_grid_net_map


def test_sensors_read_windows_of_a_tiled_grid_and_see_what_the_whole_grid_shows(tmp_path):
    tiled = OccupancyGrid.load(write_grid_net_map(tmp_path, "streets", blocks=4, block_m=100.0, resolution_m=0.2))
    whole = OccupancyGrid(codes=np.asarray(tiled.codes), resolution_m=tiled.resolution_m,
                          origin_xy_m=tiled.origin_xy_m, zones=tiled.zones, zone_index=np.asarray(tiled.zone_index))
    tiled.codes.cells_read = 0                     # the copy above read it whole; the sensors must not
    suite = SensorSuite(tiled, Scenario())
    sampler = suite.sampler
    assert not sampler._whole                      # 2000 x 2000 cells: more than one window
    snap = TrafficSnapshot(persons_xy=np.array([[150.0, 101.0], [250.0, 99.0]]))
    # along the street y = 100 m from x = 0 to 400 m, and north along x = 200 m
    poses = [(x, 100.0, 0.0) for x in np.arange(0.0, 400.0, 0.7)] + \
            [(200.0, y, np.pi / 2) for y in np.arange(0.0, 400.0, 0.9)]
    for x, y, th in poses:
        codes, _, zones = sampler.sample_with_zones(x, y, th)
        world = np.concatenate([sampler.world_points(n, x, y, th) for n in sampler.names])
        assert np.array_equal(codes, whole.lookup(world)) and np.array_equal(zones, whole.zone_at(world))
    # persons painted into the cells in view: as on the grid held in memory
    x, y, th = 146.0, 100.0, 0.0
    painted, _, _ = sampler.sample_with_zones(x, y, th, paint=lambda w: paint_dynamic_layer(w, snap))
    in_memory = SensorSuite(whole, Scenario()).sampler
    assert np.array_equal(painted, in_memory.sample_with_zones(x, y, th, paint=lambda w: paint_dynamic_layer(w, snap))[0])
    assert np.count_nonzero(painted == Code.PERSON) > 10
    # a new window every so often (reads grow with the distance driven, not with the map)
    assert sampler.windows_read >= 4
    side = 2 * sampler._half_cells + 1
    assert tiled.codes.cells_read <= sampler.windows_read * side * side
    assert sampler._flat.size - 1 <= side * side < 0.06 * tiled.codes.size   # what it holds: one window
