import numpy as np
import pytest

from cosim.world import Code, OccupancyGrid
from cosim.world.grid import Zone
from cosim.world.state import wrap_angle


def make_grid():
    codes = np.zeros((40, 60), dtype=np.uint8)
    codes[10:30, 5:55] = Code.ROAD
    codes[15:20, 20:25] = Code.CROSSWALK
    return OccupancyGrid(codes=codes, resolution_m=0.25, origin_xy_m=(100.0, 50.0), name="t")


def test_transform_round_trip():
    g = make_grid()
    rng = np.random.default_rng(0)
    rc = np.stack([rng.integers(0, 40, 500), rng.integers(0, 60, 500)], axis=-1)
    xy = g.cell_to_world(rc)
    assert np.array_equal(g.world_to_cell(xy), rc)
    # fractional points round to the cell that contains them
    jitter = rng.uniform(-0.49, 0.49, size=xy.shape) * g.resolution_m
    assert np.array_equal(g.world_to_cell(xy + jitter), rc)
    # orientation: +col -> +x, +row -> -y
    assert np.allclose(g.cell_to_world([0, 0]), [100.0, 50.0])
    assert np.allclose(g.cell_to_world([1, 1]), [100.25, 49.75])


def test_lookup_vectorised_and_clipped():
    g = make_grid()
    xy = g.cell_to_world(np.array([[17, 22], [12, 10], [0, 0], [-5, 3], [10, 1000]]))
    assert g.lookup(xy).tolist() == [Code.CROSSWALK, Code.ROAD, Code.OFF_ROAD, Code.OFF_ROAD, Code.OFF_ROAD]
    assert g.lookup(xy, outside=255).tolist()[-2:] == [255, 255]
    assert g.contains(xy).tolist() == [True, True, True, False, False]


def test_save_load_lossless(tmp_path):
    g = make_grid()
    zi = np.zeros(g.shape, np.uint16)
    zi[15:20, 20:25] = 1
    g.zone_index = zi
    g.zones = [Zone(index=1, code=Code.CROSSWALK, name="cw", polygon_xy_m=((1.0, 2.0), (3.0, 4.0), (5.0, 0.0)))]
    g.save(tmp_path / "m")
    h = OccupancyGrid.load(tmp_path / "m")
    assert np.array_equal(h.codes, g.codes) and h.codes.dtype == np.uint8
    assert np.array_equal(h.zone_index, zi)
    assert h.resolution_m == g.resolution_m and h.origin_xy_m == g.origin_xy_m
    assert h.zones == g.zones


def test_load_missing_names_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="grid.json"):
        OccupancyGrid.load(tmp_path)


def test_wrap_angle():
    assert wrap_angle(np.pi) == pytest.approx(np.pi)
    assert wrap_angle(-np.pi) == pytest.approx(np.pi)
    assert wrap_angle(3 * np.pi / 2) == pytest.approx(-np.pi / 2)
    assert np.allclose(wrap_angle(np.array([0.0, 2 * np.pi, -7.0])), [0.0, 0.0, -7.0 + 2 * np.pi])


def test_dynamic_layer_paints_persons_and_vehicles():
    from cosim.world.dynamic import paint_dynamic_layer
    from cosim.world.state import TrafficSnapshot

    g = make_grid()
    p = g.cell_to_world([12, 40])
    car = g.cell_to_world(np.array([[25, 10], [25, 16], [28, 16], [28, 10]]))
    snap = TrafficSnapshot(persons_xy=p[None, :], vehicle_footprints=car[None, :, :])
    layer = paint_dynamic_layer(g, snap)
    assert layer[12, 40] == Code.PERSON and layer[12, 41] == Code.PERSON  # 0.3 m radius > 1 cell
    assert layer[26, 13] == Code.OFF_ROAD and g.codes[26, 13] == Code.ROAD
    assert np.array_equal(paint_dynamic_layer(g, TrafficSnapshot()), g.codes)


def test_scalar_world_to_cell_is_the_array_path_to_the_bit():
    g = OccupancyGrid(np.ones((50, 80), np.uint8), resolution_m=0.2, origin_xy_m=(-3.1, 7.7))
    rng = np.random.default_rng(4)
    # random points, and points exactly on cell borders (where the rounding decides)
    pts = np.concatenate([rng.uniform(-10, 20, (2000, 2)),
                          np.stack([-3.1 + 0.1 * np.arange(-20, 200), 7.7 - 0.1 * np.arange(-20, 200)], axis=1)])
    expected = g.world_to_cell(pts)
    got = np.array([g.world_to_cell_scalar(float(x), float(y)) for x, y in pts])
    assert np.array_equal(got, expected)
