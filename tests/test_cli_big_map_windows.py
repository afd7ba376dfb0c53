"""`cosim check`, `cosim plan --plot` and `cosim show` on an imported (tiled) map read windows, never the
whole grid: with the whole-read limit at zero cells (any whole read fails) they still work."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import pytest

from conftest import run_cli
from cosim.world import grid_tiles

from sumo_helpers import write_grid_net_map


@pytest.fixture(scope="module")
def street_map(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("big_map_windows")
    write_grid_net_map(root, "streets", blocks=4, block_m=100.0, resolution_m=0.25)  # 0.4 km: 2.6 M cells
    return root


def _scenario(root: Path, mode: str, start=(0.0, 50.0), goal=(150.0, 200.0)) -> Path:
    # the netgenerate street grid: lane A0A1 runs north along x = 0 (its lane 1.6 m east of the centre)
    (root / "scenarios").mkdir(exist_ok=True)
    sc = root / "scenarios" / f"{mode}.toml"
    sc.write_text(f'''name = "{mode}"
map = "../maps/streets"
[route]
checkpoints = [[{start[0] + 1.6}, {start[1]}], [{goal[0]}, {goal[1] - 1.6}]]
start_heading_deg = 90
end_heading_deg = 0
[planner]
mode = "{mode}"
''')
    return sc


@pytest.mark.parametrize("mode", ["lanes", "grid"])
def test_check_plan_plot_and_show_read_windows(street_map, mode, monkeypatch, capsys, tmp_path):
    sc = _scenario(street_map, mode)
    monkeypatch.setattr(grid_tiles, "WHOLE_READ_LIMIT_CELLS", 0)
    code, out, err = run_cli(monkeypatch, capsys, "check", str(sc))
    assert code == 0, out + err
    assert f"ok: {sc}" in out
    png = tmp_path / "plan.png"
    code, out, err = run_cli(monkeypatch, capsys, "plan", str(sc), "--plot", str(png))
    assert code == 0, out + err
    img = cv2.imread(str(png))
    assert img is not None and img.shape[0] > 400 and img.shape[1] > 600
    show = tmp_path / "show.png"
    code, out, err = run_cli(monkeypatch, capsys, "show", str(sc), "--out", str(show))
    assert code == 0, out + err
    assert cv2.imread(str(show)) is not None


def test_check_names_the_road_point_near_a_checkpoint_off_the_road(street_map, monkeypatch, capsys):
    sc = _scenario(street_map, "grid", start=(40.0, 50.0))   # 40 m east of the street: a block's inside
    monkeypatch.setattr(grid_tiles, "WHOLE_READ_LIMIT_CELLS", 0)
    code, out, err = run_cli(monkeypatch, capsys, "check", str(sc))
    assert code == 2, out + err
    text = out + err
    assert "route.checkpoints[0]" in text and "off the road" in text and "nearest road point" in text
    # the point named lies on the street at x = 0 (within its half width + margin), about 40 m away
    hint = text.split("nearest road point clear of the edge (")[1]
    x = float(hint.split(",")[0])
    assert abs(x) < 6.0 and math.isfinite(x)


def test_show_of_a_whole_map_too_large_to_read_is_its_overview(street_map, monkeypatch, capsys, tmp_path):
    monkeypatch.setattr(grid_tiles, "WHOLE_READ_LIMIT_CELLS", 0)
    out = tmp_path / "map.png"
    code, text, err = run_cli(monkeypatch, capsys, "show", str(street_map / "maps" / "streets"), "--out", str(out))
    assert code == 0, text + err
    assert "overview" in err and "wrote" in text
    img = cv2.imread(str(out))
    assert img is not None and min(img.shape[:2]) > 600


def test_an_overview_cell_is_its_block_s_largest_code_with_the_block_s_transform():
    import numpy as np

    from cosim.world.grid import OccupancyGrid

    rng = np.random.default_rng(3)
    codes = np.where(rng.random((23, 31)) < 0.05, 1, 0).astype(np.uint8)
    codes[4, 7] = 3
    grid = OccupancyGrid(codes=codes, resolution_m=0.5, origin_xy_m=(10.0, 40.0))
    ov = grid.overview(8)                       # k = ceil(31 / 8) = 4
    assert ov.resolution_m == 2.0 and ov.shape == (6, 8)
    padded = np.zeros((24, 32), np.uint8)
    padded[:23, :31] = codes
    assert np.array_equal(ov.codes, padded.reshape(6, 4, 8, 4).max(axis=(1, 3)))
    assert ov.codes[1, 1] == 3
    # an overview cell's centre is the centre of its block of cells
    block = grid.cell_to_world(np.array([[4.0, 4.0], [7.0, 7.0]])).mean(axis=0)
    assert np.allclose(ov.cell_to_world(np.array([1.0, 1.0])), block)
    # a window's overview is the overview of the window's cells
    win = grid.overview(4, box_xy_m=(12.0, 30.0, 20.0, 38.0))
    part = grid.window(12.0, 30.0, 20.0, 38.0)
    assert win.shape == (math.ceil(part.height / 5), math.ceil(part.width / 5))
    assert np.allclose(win.cell_to_world(np.array([0.0, 0.0])),
                       part.cell_to_world(np.array([[0.0, 0.0], [4.0, 4.0]])).mean(axis=0))
