"""Seed import: the grid equals the seed's occupancy matrix cell for cell; scale, zones, route and georeference."""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.io

from conftest import require_shared
from cosim.scenario import load_scenario, resolve_map_dir
from cosim.world import Code, OccupancyGrid
from cosim.world.drawn import drawing_from_dict, rasterise_drawing
from cosim.world.georef import world_to_latlon
from cosim.world.seed_import import (SeedImportError, import_seed, read_seed_map, seed_drawing_dict,
                                     seed_px_to_world, world_to_seed_px)


@pytest.fixture(scope="module", params=["IST_campus", "car_track"])
def seed_case(request, tmp_path_factory):
    folder = require_shared("seed_maps", request.param)
    out = tmp_path_factory.mktemp(request.param)
    seed, map_dir, scen = import_seed(folder, request.param, out / "maps", out / "scenarios")
    return request.param, folder, seed, map_dir, scen


def _mat(folder, stem, var):
    return scipy.io.loadmat(str(folder / f"{stem}.mat"), mat_dtype=True)[var]


def test_grid_equals_the_seed_matrix_cell_for_cell(seed_case):
    name, folder, seed, map_dir, _ = seed_case
    occ = _mat(folder, "occupancy_matrix", "occupancy_matrix")
    s = float(_mat(folder, "map_information", "meters_from_MAP").ravel()[0])
    g = OccupancyGrid.load(map_dir)  # what was written, read back
    assert g.codes.shape == occ.shape
    assert np.array_equal(g.codes, occ.astype(np.uint8)) and np.array_equal(g.codes.astype(float), occ)
    assert g.resolution_m == s  # exactly the seed's scale
    h = occ.shape[0]
    assert g.origin_xy_m == (0.0, (h - 1) * s)
    # the transform agrees with meta.json's m_world frame for every checkpoint
    meta = json.loads((folder / "meta.json").read_text())
    for cp in meta["path_points"]:
        col, row = cp["px"]
        assert g.cell_to_world([row - 1, col - 1]) == pytest.approx(cp["m_world"], abs=1e-9)


def test_zones_cover_exactly_the_marked_cells(seed_case):
    name, folder, seed, map_dir, _ = seed_case
    g = OccupancyGrid.load(map_dir)
    counts = json.loads((folder / "meta.json").read_text())["occupancy_counts"]
    for code in (Code.CROSSWALK, Code.TRAFFIC_LIGHT, Code.STOP_SIGN, Code.SPEED_LIMIT, Code.GPS_BREAKUP):
        marked = g.codes == code
        zoned = np.isin(g.zone_index, [z.index for z in g.zones if z.code == code])
        assert np.array_equal(marked, zoned), Code(code).name
        assert int(marked.sum()) == counts.get(str(int(code)), 0)
    assert all(z.speed_limit_kmh == 10.0 for z in g.zones if z.code == Code.SPEED_LIMIT)
    expected = {"IST_campus": {2: 1, 3: 1, 7: 1, 6: 6}, "car_track": {3: 1, 4: 1, 7: 1}}[name]
    got: dict[int, int] = {}
    for z in g.zones:
        got[z.code] = got.get(z.code, 0) + 1
    assert got == expected


def test_checkpoints_and_headings_round_trip(seed_case):
    name, folder, seed, map_dir, scen_path = seed_case
    pts_px = _mat(folder, "path_points", "path_points")
    orient = _mat(folder, "path_orientation", "path_orientation").ravel()
    g = seed.grid
    assert np.allclose(world_to_seed_px(seed.checkpoints_xy_m, g.height, g.resolution_m), pts_px, atol=1e-9)
    sc = load_scenario(scen_path)
    assert np.allclose(np.array(sc.route.checkpoints), seed.checkpoints_xy_m, atol=1e-12)
    assert (sc.route.start_heading_deg, sc.route.end_heading_deg) == tuple(orient)
    # every checkpoint reads the code the seed documents under it
    codes = g.lookup(np.array(sc.route.checkpoints)).tolist()
    assert codes == {"IST_campus": [1, 1], "car_track": [1, 3, 1]}[name]
    assert sc.planner.mode == "seed" and sc.vehicle.max_speed_kmh == 20.0
    assert sc.vehicle.energy_J == 5e6 and sc.vehicle.collision_threshold_m == 0.1
    # the stored routes were made with these safety distances (seed-maps.md section 4)
    assert (sc.planner.safe_distance_m, sc.planner.forbidden_distance_m) == {
        "IST_campus": (0.5, 1.0), "car_track": (1.0, 1.5)}[name]
    # the scenario finds its map folder (written outside maps/, referred to by a relative path)
    assert resolve_map_dir(sc, scen_path.parent).resolve() == map_dir.resolve()


def test_georeference_reproduces_the_reference_points(seed_case):
    name, folder, seed, map_dir, _ = seed_case
    g = OccupancyGrid.load(map_dir)
    if name == "car_track":
        assert g.georeference is None
        return
    refs = json.loads((folder / "meta.json").read_text())["georeference"]["reference_points"]
    for r in refs:
        xy = seed_px_to_world(np.array(r["px"]), g.height, g.resolution_m)
        assert world_to_latlon(g.georeference, xy) == pytest.approx([r["lat_deg"], r["lon_deg"]], abs=1e-12)
    # the seed's formula at another pixel: lat linear in row, lon linear in col
    (a, b) = refs
    col, row = 1000.0, 300.0
    lat = a["lat_deg"] + (row - a["px"][1]) * (b["lat_deg"] - a["lat_deg"]) / (b["px"][1] - a["px"][1])
    lon = a["lon_deg"] + (col - a["px"][0]) * (b["lon_deg"] - a["lon_deg"]) / (b["px"][0] - a["px"][0])
    xy = seed_px_to_world(np.array([col, row]), g.height, g.resolution_m)
    assert world_to_latlon(g.georeference, xy) == pytest.approx([lat, lon], abs=1e-12)


@pytest.mark.slow
def test_drawing_of_the_seed_polygons_rasterises_back(seed_case):
    """The annotation written beside the grid re-rasterises to the seed matrix (IST: 5 edge pixels differ)."""
    name, folder, seed, map_dir, _ = seed_case
    d = drawing_from_dict(json.loads((map_dir / "drawing.json").read_text()))
    g = rasterise_drawing(d)
    diff = int(np.count_nonzero(g.codes != seed.grid.codes))
    assert diff == {"IST_campus": 5, "car_track": 0}[name]
    assert d.metres_per_pixel == seed.grid.resolution_m


def test_a_folder_without_the_matrix_is_a_clear_error(tmp_path):
    with pytest.raises(SeedImportError, match="occupancy_matrix.mat not found"):
        read_seed_map(tmp_path)
    with pytest.raises(SeedImportError, match="not a folder"):
        read_seed_map(tmp_path / "nope")
    with pytest.raises(SeedImportError, match="plain folder name"):
        import_seed(tmp_path, "../x", tmp_path, tmp_path)


@pytest.mark.slow
def test_import_with_the_net_keeps_the_seed_grid_and_links_the_light(tmp_path):
    folder = require_shared("seed_maps", "car_track")
    seed, map_dir, _ = import_seed(folder, "car_track", tmp_path / "maps", tmp_path / "scenarios", build_net=True)
    net = tmp_path / "sumo_nets" / "car_track" / "car_track.net.xml"
    assert net.is_file()
    g = OccupancyGrid.load(map_dir)
    occ = _mat(folder, "occupancy_matrix", "occupancy_matrix")
    assert np.array_equal(g.codes, occ.astype(np.uint8))
    light = [z for z in g.zones if z.code == Code.TRAFFIC_LIGHT]
    assert len(light) == 1 and light[0].tls_id and light[0].link_index is not None
    assert g.source["kind"] == "seed" and g.source["net"].endswith("car_track.net.xml")
    # the light's SUMO junction is in the net
    import sumolib
    assert light[0].tls_id in {t.getID() for t in sumolib.net.readNet(str(net)).getTrafficLights()}


def _write_plus_seed_folder(folder):
    """A seed map folder of a 100 m plus at 0.5 m: two 7 m roads crossing at (50, 50), their road polygons,
    a route east along the road from x = 10 m to 90 m (1-based seed pixels [col, row])."""
    n, s = 200, 0.5
    occ = np.zeros((n, n))
    occ[92:107, :] = 1   # y 46.5..53.5 m: rows H - y/s (1-based) = 93..107
    occ[:, 93:107] = 1   # x 46.5..53.5 m: cols x/s + 1 = 94..108
    roads = np.empty((1, 2), dtype=object)
    roads[0, 0] = np.array([[1, 93], [200, 93], [200, 107], [1, 107]], float)
    roads[0, 1] = np.array([[94, 1], [108, 1], [108, 200], [94, 200]], float)
    folder.mkdir(parents=True)
    scipy.io.savemat(folder / "occupancy_matrix.mat", {"occupancy_matrix": occ})
    scipy.io.savemat(folder / "map_information.mat", {"meters_from_MAP": s})
    scipy.io.savemat(folder / "roads.mat", {"roads": roads})
    scipy.io.savemat(folder / "path_points.mat", {"path_points": np.array([[21.0, 96.5], [181.0, 96.5]])})
    scipy.io.savemat(folder / "path_orientation.mat", {"path_orientation": np.array([[0.0], [0.0]])})
    return folder


def test_import_seed_builds_a_left_hand_net_when_asked(tmp_path, monkeypatch, capsys):
    from conftest import run_cli
    from cosim.world.traffic_side import net_is_lefthand

    folder = _write_plus_seed_folder(tmp_path / "plus_seed")
    for flag, lefthand, reason in (("--lefthand", True, "left-hand (--lefthand given)"),
                                   (None, False, "right-hand (the map has no location")):
        name = "left" if lefthand else "plain"
        code, out, err = run_cli(monkeypatch, capsys, "import", "seed", str(folder), "--name", name,
                                 "--out-dir", str(tmp_path / "out"), *([flag] if flag else []))
        assert code == 0, err
        assert f"traffic: {reason}" in out
        net_file = tmp_path / "out" / "sumo_nets" / name / f"{name}.net.xml"
        assert net_is_lefthand(net_file) is lefthand
        # the grid stays the seed's matrix, cell for cell, either way
        occ = scipy.io.loadmat(str(folder / "occupancy_matrix.mat"))["occupancy_matrix"]
        assert np.array_equal(OccupancyGrid.load(tmp_path / "out" / "maps" / name).codes, occ.astype(np.uint8))
