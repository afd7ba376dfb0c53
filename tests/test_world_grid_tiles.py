"""Tiled grids: reads equal numpy's slices bit for bit, a net rasterised as tiles equals the one made in
memory, windows of a tiled grid equal the whole grid's slices, and whole reads of big grids are refused."""

from __future__ import annotations

import numpy as np
import pytest

from cosim import paths
from cosim.world import grid_tiles
from cosim.world.codes import Code
from cosim.world.grid import OccupancyGrid, TiledGrid, shared_grid
from cosim.world.grid_tiles import TiledArray, TileWriter, WholeGridError
from cosim.world.net_raster import RasterOptions, rasterise_net

from sumo_helpers import write_grid_net_map


def _layer(rng, shape, dtype):
    """A layer with constant tiles (0 and 7), noisy tiles and a ragged last tile row and column."""
    a = np.zeros(shape, dtype)
    a[40:90, 10:200] = rng.integers(0, 5, (50, 190))
    a[:32, 64:96] = 7
    a[-3:, -5:] = rng.integers(0, 60000 if dtype == np.uint16 else 255, (3, 5))
    return a


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_tiled_layer_reads_equal_numpy_slices(tmp_path, dtype):
    rng = np.random.default_rng(3)
    shape, t = (101, 213), 32
    a = _layer(rng, shape, dtype)
    w = TileWriter(tmp_path, "layer", shape, dtype, t)
    rows, cols = w.band_shape()
    for r0 in range(0, shape[0], rows):
        band = np.zeros((rows, cols), dtype)
        band[:min(rows, shape[0] - r0), :shape[1]] = a[r0:r0 + rows]
        w.write_band(band)
    w.close()
    tiled = TiledArray(tmp_path, "layer", shape, dtype, t)
    assert int(tiled.index.max()) + 1 < tiled.index.size     # constant tiles are not stored
    assert np.array_equal(np.asarray(tiled), a) and np.asarray(tiled).dtype == dtype
    for _ in range(200):
        r0, c0 = rng.integers(0, shape[0]), rng.integers(0, shape[1])
        r1, c1 = rng.integers(r0, shape[0] + 1), rng.integers(c0, shape[1] + 1)
        assert np.array_equal(tiled[r0:r1, c0:c1], a[r0:r1, c0:c1])
    rr, cc = rng.integers(0, shape[0], 500), rng.integers(0, shape[1], 500)
    assert np.array_equal(tiled[rr, cc], a[rr, cc])
    assert all(tiled[int(r), int(c)] == a[r, c] for r, c in zip(rr[:50], cc[:50]))
    assert tiled[-1, -1] == a[-1, -1]
    assert np.array_equal(tiled.value_counts(), np.bincount(a.ravel()))
    with pytest.raises(IndexError):
        tiled[shape[0], 0]
    with pytest.raises(IndexError):
        tiled.read(0, shape[0] + 1, 0, 5)


def test_a_net_rasterised_as_tiles_is_the_grid_made_in_memory(tmp_path):
    net = paths.SUMO_NETS_DIR / "campus" / "campus.net.xml"
    opt = RasterOptions(resolution_m=0.2)
    mem = rasterise_net(net, opt, name="campus")
    tiled = rasterise_net(net, opt, name="campus", tiles_dir=tmp_path / "campus")
    tiled.save(tmp_path / "campus")
    back = OccupancyGrid.load(tmp_path / "campus")
    assert isinstance(back, TiledGrid) and back.tiled and not mem.tiled
    assert back.shape == mem.shape and back.origin_xy_m == mem.origin_xy_m and back.zones == mem.zones
    assert np.array_equal(np.asarray(back.codes), mem.codes)
    assert np.array_equal(np.asarray(back.zone_index), mem.zone_index)
    assert np.array_equal(back.code_counts(), mem.code_counts())
    assert mem.code_counts()[Code.TRAFFIC_LIGHT] > 0 and len(mem.zones) > 5
    # windows: the whole grid's slices, bit for bit, and the same transform
    rng = np.random.default_rng(0)
    x0, y0, x1, y1 = mem.bounds_xy_m
    for _ in range(20):
        xa, xb = np.sort(rng.uniform(x0 - 20, x1 + 20, 2))
        ya, yb = np.sort(rng.uniform(y0 - 20, y1 + 20, 2))
        wt, wm = back.window(xa, ya, xb, yb), mem.window(xa, ya, xb, yb)
        r0, r1, c0, c1 = mem.window_cells(xa, ya, xb, yb)
        assert np.array_equal(wt.codes, mem.codes[r0:r1, c0:c1]) and np.array_equal(wt.codes, wm.codes)
        assert np.array_equal(wt.zone_index, mem.zone_index[r0:r1, c0:c1])
        assert wt.origin_xy_m == wm.origin_xy_m
    pts = rng.uniform((x0, y0), (x1, y1), (2000, 2))
    assert np.array_equal(back.lookup(pts), mem.lookup(pts)) and np.array_equal(back.zone_at(pts), mem.zone_at(pts))
    w = back.window(-50.0, -50.0, 50.0, 50.0)
    inner = pts[(np.abs(pts) < 45.0).all(axis=1)]
    assert len(inner) > 10 and np.array_equal(w.lookup(inner), mem.lookup(inner))


def test_street_grid_tiles_and_memory_agree_and_big_grids_are_not_read_whole(tmp_path, monkeypatch):
    map_dir = write_grid_net_map(tmp_path, "streets", blocks=3, block_m=80.0, resolution_m=0.25)
    grid = shared_grid(map_dir)
    assert grid.tiled and shared_grid(map_dir) is grid            # one object per folder in a process
    mem = rasterise_net(tmp_path / "sumo_nets" / "streets" / "streets.net.xml", RasterOptions(resolution_m=0.25))
    assert np.array_equal(np.asarray(grid.codes), mem.codes)
    assert mem.code_counts()[Code.ROAD] > 0.05 * mem.codes.size
    monkeypatch.setattr(grid_tiles, "WHOLE_READ_LIMIT_CELLS", grid.codes.size - 1)
    with pytest.raises(WholeGridError, match="read a window"):
        np.asarray(grid.codes)
    assert grid.window(0.0, 0.0, 30.0, 30.0).codes.shape == (121, 121)   # windows still work


def test_in_memory_rasterising_refuses_what_tiles_take(monkeypatch):
    from cosim.errors import CosimError
    from cosim.world import net_raster

    monkeypatch.setattr(net_raster, "MAX_IN_MEMORY_CELLS", 1000)
    with pytest.raises(CosimError, match="write it as tiles"):
        rasterise_net(paths.SUMO_NETS_DIR / "track" / "track.net.xml", RasterOptions(resolution_m=0.2))


def _rss_file_kb() -> int:
    """This process's resident file-backed pages (kB): what a memory-mapped layer adds when read."""
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith("RssFile:"))


def test_an_overview_of_a_tiled_grid_holds_a_band_of_its_tiles_not_the_layer(tmp_path):
    """The pages of the tile rows passed are let go (the page cache keeps them): the process holds a band."""
    rng = np.random.default_rng(5)
    shape, t = (6144, 6144), 256                      # 36 MiB of noisy tiles, none constant
    w = TileWriter(tmp_path, "codes", shape, np.uint8, t)
    full = np.zeros(shape, np.uint8)
    for r0 in range(0, shape[0], t):
        band = rng.integers(0, 8, w.band_shape(), dtype=np.uint8)
        full[r0:r0 + t] = band
        w.write_band(band)
    w.close()
    grid = TiledGrid(codes=TiledArray(tmp_path, "codes", shape, np.uint8, t), resolution_m=0.2,
                     origin_xy_m=(0.0, 0.0))
    assert grid.codes.nbytes_on_disk == shape[0] * shape[1]
    before = _rss_file_kb()
    ov = grid.overview(512)                            # k = 12: bands of 12 rows, 21 bands a tile row
    grew_mib = (_rss_file_kb() - before) / 1024
    assert np.array_equal(ov.codes, full.reshape(512, 12, 512, 12).max(axis=(1, 3)))
    assert grew_mib < 8.0, grew_mib                    # without letting go: the whole 36 MiB
    grid.codes.release_pages()
    assert np.array_equal(grid.codes[100:400, 5000:6000], full[100:400, 5000:6000])  # reads map again
