"""`cosim scenario new`: a scenario from two points (lat,lon, x,y with --xy, or a street name), its
checkpoints on lane centres with the lanes' headings; on both shipped OSM campuses (imported into a
temporary folder from ../shared) its first run reaches the goal with no contact."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from conftest import PROJECT_ROOT, run_cli
from cosim.guidance.lanes_mode import lane_graph, min_turn_radius_m
from cosim.scenario import VehicleConfig, load_scenario
from cosim.world.georef import world_to_latlon
from cosim.world.grid import OccupancyGrid
from cosim.world.lane_network import load_lane_network

sys.path.insert(0, str(PROJECT_ROOT / "benchmarks"))
from lane_routes import import_osm_campus  # noqa: E402

CAMPUS_NET = PROJECT_ROOT / "sumo_nets" / "campus" / "campus.net.xml"


def assert_on_lane_centres(path, net_file):
    """Every checkpoint on a car lane's centre line, the start and goal headed along it."""
    sc = load_scenario(path)
    graph = lane_graph(load_lane_network(net_file), min_turn_radius_m(VehicleConfig()))
    cps = np.asarray(sc.route.checkpoints, float)
    for i, xy in enumerate(cps):
        heading = sc.route.start_heading_rad if i == 0 else sc.route.end_heading_rad if i == len(cps) - 1 else None
        hit = graph.nearest(xy, heading)
        assert hit.distance_m < 0.01, (i, xy, hit)
        if heading is not None:
            assert abs(math.remainder(heading - hit.heading_rad, 2 * math.pi)) < math.radians(0.5)
    return sc


def test_from_world_metres_on_the_campus(tmp_path, monkeypatch, capsys):
    out = tmp_path / "s.toml"
    code, stdout, err = run_cli(monkeypatch, capsys, "scenario", "new", "campus", "--from", "60,146.5",
                                "--via", "262,200", "--to", "190,261", "--xy", "--out", str(out))
    assert code == 0, err
    assert f"wrote {out}: 3 checkpoints" in stdout
    sc = assert_on_lane_centres(out, CAMPUS_NET)
    assert sc.map == "campus"
    assert sc.route.start_heading_deg == pytest.approx(0.0, abs=1.0)        # the eastbound lane
    assert abs(math.remainder(sc.route.end_heading_deg - 180.0, 360.0)) < 1.0  # the westbound lane
    code, stdout, err = run_cli(monkeypatch, capsys, "check", str(out))
    assert code == 0, err
    assert "on road: yes" in stdout
    # an existing file is kept unless --force
    code, _, err = run_cli(monkeypatch, capsys, "scenario", "new", "campus", "--from", "60,146.5", "--to",
                           "190,261", "--xy", "--out", str(out))
    assert code == 2 and "already exists" in err and "--force" in err


def test_from_lat_lon_on_the_campus(tmp_path, monkeypatch, capsys):
    grid = OccupancyGrid.load(PROJECT_ROOT / "maps" / "campus")
    (la0, lo0), (la1, lo1) = world_to_latlon(grid.georeference, np.array([[60.0, 146.5], [190.0, 261.0]]))
    out = tmp_path / "ll.toml"
    code, _, err = run_cli(monkeypatch, capsys, "scenario", "new", "campus", "--from", f"{la0:.7f},{lo0:.7f}",
                           "--to", f"{la1:.7f},{lo1:.7f}", "--out", str(out))
    assert code == 0, err
    sc = assert_on_lane_centres(out, CAMPUS_NET)
    assert np.allclose(sc.route.checkpoints[0], (60.0, 146.3), atol=0.5)


@pytest.mark.parametrize("args, needles", [
    (["campus", "--from", "60,146.5", "--to", "900,100", "--xy"], ["--to 900,100", "outside map 'campus'"]),
    (["campus", "--from", "60,146.5", "--to", "100,100", "--xy"], ["--to", "not within 25 m of a car lane"]),
    (["campus", "--from", "Main Street", "--to", "190,261", "--xy"], ["--from: no street named 'Main Street'"]),
    (["campus", "--from", "95,0", "--to", "1,1"], ["not a latitude,longitude", "--xy"]),
    (["track", "--from", "38.7,-9.1", "--to", "38.7,-9.2"], ["--from: lat/lon needs a georeferenced map"]),
    (["nowhere", "--from", "1,1", "--to", "2,2"], ["MAP 'nowhere': not a map folder"]),
])
def test_bad_points_name_the_option_and_the_fix(tmp_path, monkeypatch, capsys, args, needles):
    out = tmp_path / "bad.toml"
    code, _, err = run_cli(monkeypatch, capsys, "scenario", "new", *args, "--out", str(out))
    assert code == 2, err
    for n in needles:
        assert n in err, (n, err)
    assert not out.exists()


@pytest.fixture(scope="module")
def osm_campuses(tmp_path_factory, osm_dir):
    root = tmp_path_factory.mktemp("osm_campuses")
    return {name: import_osm_campus(f"{name}.osm", root, name)
            for name in ("uce_quito", "montgomery_college_rockville")}


def test_a_street_name_is_a_point(osm_campuses, tmp_path, monkeypatch, capsys):
    map_dir, net = osm_campuses["uce_quito"]
    out = tmp_path / "streets.toml"
    code, stdout, err = run_cli(monkeypatch, capsys, "scenario", "new", str(map_dir), "--from", "bolivia",
                                "--to", "N23", "--out", str(out))
    assert code == 0, err
    assert "street 'Bolivia'" in stdout and "street 'N23'" in stdout
    assert_on_lane_centres(out, net)


def test_street_names_come_from_the_lane_cache_with_no_net_parse(osm_campuses, tmp_path, monkeypatch, capsys):
    """The cached lanes give the campuses' streets as sumolib's edges do (names with accents too), and a
    street's scenario is written without parsing the net once the cache exists."""
    import sumolib.net

    from cosim import lane_cache, paths
    from cosim.world.checkpoint_formats import street_names
    from sumo_helpers import sumolib_street_names

    monkeypatch.setattr(paths, "RUNS_DIR", tmp_path / "runs")
    for name, (_, net_file) in osm_campuses.items():
        reference = sumolib_street_names(net_file)
        lane_cache.cached_lane_network(net_file)  # what a run (or a show) writes first
        assert list(street_names(lane_cache.cached_lane_network(net_file)).items()) == list(reference.items()), name
        assert len(reference) >= 5, name
    assert "Andrés de Artieda" in street_names(lane_cache.cached_lane_network(osm_campuses["uce_quito"][1]))
    map_dir, net = osm_campuses["uce_quito"]
    monkeypatch.setattr(sumolib.net, "readNet", lambda *a, **k: (_ for _ in ()).throw(AssertionError("parsed")))
    out = tmp_path / "streets.toml"
    code, stdout, err = run_cli(monkeypatch, capsys, "scenario", "new", str(map_dir), "--from", "bolivia",
                                "--to", "N23", "--out", str(out))
    assert code == 0, err
    assert "street 'Bolivia'" in stdout and "street 'N23'" in stdout
    cps = load_scenario(out).route.checkpoints
    assert len(cps) == 2 and math.dist(cps[0], cps[1]) > 100.0


#: per campus: start and goal (lat, lon) about 400 m apart along its streets
CAMPUS_POINTS = {
    "uce_quito": ("-0.2025624,-78.5059334", "-0.2008806,-78.5049273"),
    "montgomery_college_rockville": ("39.0963851,-77.1547998", "39.0962218,-77.1586557"),
}


@pytest.mark.parametrize("campus", sorted(CAMPUS_POINTS))
def test_the_first_run_of_a_new_scenario_reaches_the_goal_with_no_contact(osm_campuses, tmp_path, monkeypatch,
                                                                          capsys, campus):
    from cosim.master import RunOptions, run_scenario

    map_dir, net = osm_campuses[campus]
    start, goal = CAMPUS_POINTS[campus]
    out = tmp_path / f"{campus}.toml"
    code, _, err = run_cli(monkeypatch, capsys, "scenario", "new", str(map_dir), "--from", start, "--to", goal,
                           "--out", str(out))
    assert code == 0, err
    sc = assert_on_lane_centres(out, net)
    code, stdout, err = run_cli(monkeypatch, capsys, "check", str(out))
    assert code == 0, err
    result = run_scenario(sc, out.parent, RunOptions(transport="inprocess", out=tmp_path / "run", plots=False,
                                                    animation=False, progress=False))
    s = result.summary
    assert result.reached_goal, (result.end_reason, s["contacts"])
    assert s["collisions"] == 0, s["contacts"]
    assert 300.0 < s["distance_driven_m"] < 600.0
    assert s["cross_track_error_max_m"] < 0.5
