"""`cosim import net` / `cosim import sumocfg` (files made here by netgenerate and randomTrips), and the
choice of left-hand traffic (flag, net, location)."""

from __future__ import annotations

import json
import re
import shutil

import numpy as np
import pytest

from cosim.world.codes import Code
from cosim.world.grid import OccupancyGrid
from cosim.world.net_lanes import read_net
from cosim.world.osm import import_osm
from cosim.world.sumo_import import import_net, import_sumocfg
from cosim.world.sumo_material import MATERIAL_FILE, load_sumo_material
from cosim.world.sumocfg import read_sumocfg
from cosim.world.traffic_side import choose_traffic_side, lefthand_country_of, net_is_lefthand

from conftest import run_cli
from sumo_helpers import grid_demand, grid_net, netgenerate, write_straight_osm, write_sumocfg

#: (lat, lon) of places to build OSM extracts at
LONDON = (51.5246, -0.1340)
TOKYO = (35.7128, 139.7620)
LISBON = (38.7368, -9.1398)


def box_around(lat: float, lon: float, half_deg: float = 0.005) -> tuple[float, float, float, float]:
    return (lon - half_deg, lat - half_deg, lon + half_deg, lat + half_deg)


# --------------------------------------------------------------------------- the table of left-hand countries
@pytest.mark.parametrize("lat, lon, country", [
    (*LONDON, "United Kingdom of Great Britain and Northern Ireland"), (55.95, -3.19, "United Kingdom of Great "
                                                                      "Britain and Northern Ireland"),
    (53.35, -6.26, "Ireland"), (*TOKYO, "Japan"), (28.61, 77.21, "India"), (-33.87, 151.21, "Australia"),
    (-36.85, 174.76, "New Zealand"), (-26.20, 28.05, "South Africa"), (1.35, 103.82, "Singapore"),
    (*LISBON, None), (48.86, 2.35, None), (-0.21, -78.49, None), (40.71, -74.01, None), (52.52, 13.40, None)])
def test_a_campus_box_is_placed_in_its_country(lat, lon, country):
    assert lefthand_country_of(box_around(lat, lon)) == country


def test_the_flag_wins_over_the_location_and_a_box_across_a_border_is_not_inside():
    tokyo = box_around(*TOKYO)
    assert choose_traffic_side(None, tokyo).lefthand and "Japan" in choose_traffic_side(None, tokyo).reason
    assert not choose_traffic_side(False, tokyo).lefthand
    assert choose_traffic_side(True, box_around(*LISBON)).lefthand
    assert not choose_traffic_side(None, None).lefthand  # no location: right-hand, said so
    assert "no location" in choose_traffic_side(None, None).reason
    # Dover - Calais: half in England, half in France
    assert lefthand_country_of((1.2, 50.9, 2.0, 51.2)) is None


# --------------------------------------------------------------------------- OSM import picks the side
def test_osm_import_in_london_builds_a_left_hand_net_and_the_flag_overrides(tmp_path):
    osm = write_straight_osm(tmp_path, 200.0, origin=LONDON)
    auto = import_osm(osm, "london", out_root=tmp_path / "a")
    assert auto.traffic_side.lefthand and net_is_lefthand(auto.net_file)
    assert OccupancyGrid.load(auto.map_dir).source["traffic_side"] == "left"
    assert "--lefthand" in OccupancyGrid.load(auto.map_dir).source["netconvert_options"]
    forced = import_osm(osm, "london", out_root=tmp_path / "b", lefthand=False)
    assert not forced.traffic_side.lefthand and not net_is_lefthand(forced.net_file)
    # the eastbound lane lies north of the road's axis (y = 0 at the extract's origin) on the left-hand net
    east_left = [l for e in read_net(auto.net_file).getEdges() for l in e.getLanes()
                 if l.allows("passenger") and np.diff(np.asarray(l.getShape())[:, 0]).sum() > 100]
    east_right = [l for e in read_net(forced.net_file).getEdges() for l in e.getLanes()
                  if l.allows("passenger") and np.diff(np.asarray(l.getShape())[:, 0]).sum() > 100]
    y_axis = 0.5 * (np.mean([np.asarray(l.getShape())[:, 1].mean() for l in east_left])
                    + np.mean([np.asarray(l.getShape())[:, 1].mean() for l in east_right]))
    assert all(np.asarray(l.getShape())[:, 1].mean() > y_axis + 1.0 for l in east_left)
    assert all(np.asarray(l.getShape())[:, 1].mean() < y_axis - 1.0 for l in east_right)
    lisbon = import_osm(write_straight_osm(tmp_path, 200.0, name="lisbon.osm"), "lisbon", out_root=tmp_path / "c")
    assert not lisbon.traffic_side.lefthand and not net_is_lefthand(lisbon.net_file)


# --------------------------------------------------------------------------- import net
def test_import_net_takes_a_netgenerate_net_as_it_is(tmp_path):
    src = grid_net(tmp_path / "grid.net.xml")
    r = import_net(src, "grid", out_root=tmp_path / "out")
    assert r.net_file.read_bytes() == src.read_bytes()  # no netconvert pass: the net as it is
    grid = OccupancyGrid.load(r.map_dir)
    assert grid.source["kind"] == "sumo_net" and grid.source["traffic_side"] == "right"
    assert grid.source["lint"]["traffic_lights"] == 9 and grid.source["lint"]["dead_ends"] == 0
    assert grid.source["lint"]["largest_component_share"] == 1.0
    lights = [z for z in grid.zones if z.code == Code.TRAFFIC_LIGHT]
    assert len(lights) == 24 and {z.tls_id for z in lights} == {f"{c}{r_}" for c in "ABC" for r_ in "012"}
    counts = grid.code_counts()
    assert counts[Code.CROSSWALK] > 5000 and counts[Code.ROAD] > 100_000
    record = json.loads((r.net_file.parent / "import.json").read_text())
    assert record["source"] == "grid.net.xml" and record["traffic_side"]["lefthand"] is False
    assert load_sumo_material(r.net_file) is None  # a net alone brings no demand


def test_import_net_converts_to_the_side_asked_and_widens_narrow_lanes(tmp_path):
    src = netgenerate(tmp_path / "narrow.net.xml", "--grid", "--grid.number", "2", "--grid.length", "80",
                      "--default.lanewidth", "2.0")
    r = import_net(src, "narrow", out_root=tmp_path / "out", lefthand=True)
    assert net_is_lefthand(r.net_file) and r.traffic_side.reason == "--lefthand given"
    net = read_net(r.net_file)
    widths = [l.getWidth() for e in net.getEdges() if not e.getFunction() for l in e.getLanes()
              if l.allows("passenger")]
    assert min(widths) == pytest.approx(2.31) and r.lint.lanes_widened == len(widths)
    # A0 -> A1 runs north along x = 0: its lane now lies west of the axis (left-hand)
    assert np.asarray(net.getEdge("A0A1").getLane(0).getShape())[:, 0].mean() < -0.5
    # a left-hand net stays left-hand without a flag, and --righthand brings it back
    again = import_net(r.net_file, "again", out_root=tmp_path / "out")
    assert again.traffic_side.lefthand and "the net is left-hand" in again.traffic_side.reason
    back = import_net(r.net_file, "back", out_root=tmp_path / "out", lefthand=False)
    assert not net_is_lefthand(back.net_file)
    assert np.asarray(read_net(back.net_file).getEdge("A0A1").getLane(0).getShape())[:, 0].mean() > 0.5


def test_import_net_of_a_georeferenced_right_hand_net_in_london_goes_left(tmp_path):
    right = import_osm(write_straight_osm(tmp_path, 200.0, origin=LONDON), "ldn", out_root=tmp_path / "a",
                       lefthand=False)
    r = import_net(right.net_file, "ldn2", out_root=tmp_path / "b")
    assert r.traffic_side.lefthand and "United Kingdom" in r.traffic_side.reason
    assert net_is_lefthand(r.net_file)
    assert OccupancyGrid.load(r.map_dir).georeference is not None


# --------------------------------------------------------------------------- import sumocfg
@pytest.fixture(scope="module")
def demand_files(tmp_path_factory):
    """grid_demand's files, made once."""
    return grid_demand(tmp_path_factory.mktemp("demand"))


def _demand(folder, demand_files):
    for f in demand_files.iterdir():
        shutil.copyfile(f, folder / f.name)


def test_import_sumocfg_copies_its_demand_beside_the_net(tmp_path, demand_files):
    _demand(tmp_path, demand_files)
    cfg = read_sumocfg(write_sumocfg(tmp_path))
    assert [p.name for p in cfg.route_files] == ["cars.rou.xml", "walks.rou.xml"]
    assert cfg.not_taken == {"begin": "0", "end": "300", "step-length": "0.5", "seed": "42", "time-to-teleport": "100"}
    r = import_sumocfg(cfg.path, "demo", out_root=tmp_path / "out")
    m = load_sumo_material(r.net_file)
    assert m.route_files == ("sumo/cars.rou.xml", "sumo/walks.rou.xml") and m.additional_files == ("sumo/tls.add.xml",)
    assert [f.name for f in m.files] == ["tls.add.xml", "cars.rou.xml", "walks.rou.xml"]  # SUMO's load order
    assert all(f.read_bytes() == (tmp_path / f.name).read_bytes() for f in m.files)
    assert m.sumo_args() == ["--additional-files", ",".join(str(f) for f in m.files)]
    assert m.origin["replaced_by_scenario"]["step-length"] == "simulation.dt_s"
    assert m.origin["replaced_by_scenario"]["seed"] == "simulation.seed"
    lines = "\n".join(r.report_lines())
    assert "2 route file(s), 1 additional file(s)" in lines and "time-to-teleport" in lines
    assert "warmup_s" not in lines  # it begins at 0
    late = tmp_path / "late.sumocfg"
    late.write_text(cfg.path.read_text().replace('<begin value="0"/>', '<begin value="1:00:00"/>'))
    late_lines = "\n".join(import_sumocfg(late, "late", out_root=tmp_path / "out").report_lines())
    assert "late.sumocfg begins at 3600 s: set traffic.warmup_s = 3600" in late_lines
    assert OccupancyGrid.load(r.map_dir).source["kind"] == "sumocfg"
    # a copy lost later is named at run time, with the fix
    (r.net_file.parent / m.route_files[0]).unlink()
    with pytest.raises(Exception, match=r"cars\.rou\.xml.*not there.*import sumocfg"):
        load_sumo_material(r.net_file)


@pytest.mark.parametrize("case, pattern", [
    ("no net", r"names no net"),
    ("net missing", r"the net of demo\.sumocfg \(net-file\) .*nowhere\.net\.xml not found"),
    ("route missing", r"route file of demo\.sumocfg \(route-files\) .*ghost\.rou\.xml not found"),
    ("broken route", r"route file of demo\.sumocfg \(route-files\) .*broken\.rou\.xml: not well-formed XML \(line 3"),
    ("broken config", r"SUMO configuration .*demo\.sumocfg: not well-formed XML"),
    ("missing config", r"SUMO configuration .*absent\.sumocfg not found"),
])
def test_bad_configurations_exit_2_naming_the_file(tmp_path, monkeypatch, capsys, demand_files, case, pattern):
    _demand(tmp_path, demand_files)
    (tmp_path / "broken.rou.xml").write_text("<routes>\n<vehicle id='a' depart='0'>\n</routes>\n")
    cfg = {"no net": lambda: write_sumocfg(tmp_path, net=None),
           "net missing": lambda: write_sumocfg(tmp_path, net="nowhere.net.xml"),
           "route missing": lambda: write_sumocfg(tmp_path, routes="cars.rou.xml,ghost.rou.xml"),
           "broken route": lambda: write_sumocfg(tmp_path, routes="broken.rou.xml"),
           "broken config": lambda: (tmp_path / "demo.sumocfg").write_text("<configuration><input>")
           and tmp_path / "demo.sumocfg",
           "missing config": lambda: tmp_path / "absent.sumocfg"}[case]()
    code, out, err = run_cli(monkeypatch, capsys, "import", "sumocfg", str(cfg), "--name", "bad",
                             "--out-root", str(tmp_path / "out"))
    assert code == 2, (out, err)
    assert re.search(pattern, " ".join(err.split())), err
    assert not (tmp_path / "out" / "maps" / "bad").exists()  # nothing half-written


def test_import_net_cli_refuses_what_is_not_a_net(tmp_path, monkeypatch, capsys):
    (tmp_path / "broken.net.xml").write_text("<net>\n<edge id='a'>\n")
    code, _, err = run_cli(monkeypatch, capsys, "import", "net", str(tmp_path / "broken.net.xml"), "--name", "x",
                           "--out-root", str(tmp_path / "out"))
    assert code == 2 and "broken.net.xml: not well-formed XML" in err
    code, _, err = run_cli(monkeypatch, capsys, "import", "net", str(tmp_path / "none.net.xml"), "--name", "x",
                           "--out-root", str(tmp_path / "out"))
    assert code == 2 and "none.net.xml not found" in err
    (tmp_path / "a.osm").write_text("<osm/>")
    code, _, err = run_cli(monkeypatch, capsys, "import", "net", str(tmp_path / "a.osm"), "--name", "x",
                           "--out-root", str(tmp_path / "out"))
    assert code == 2 and "expected a SUMO network" in err
    grid_net(tmp_path / "ok.net.xml")
    code, out, _ = run_cli(monkeypatch, capsys, "import", "net", str(tmp_path / "ok.net.xml"), "--name", "ok",
                           "--out-root", str(tmp_path / "out"), "--lefthand")
    assert code == 0 and "traffic: left-hand (--lefthand given)" in out
    assert (tmp_path / "out" / "sumo_nets" / "ok" / "ok.net.xml").is_file()
    assert not (tmp_path / "out" / "sumo_nets" / "ok" / MATERIAL_FILE).exists()


def test_a_light_zone_without_a_straight_link_follows_the_near_side_turn(tmp_path):
    """Southbound into the T junction B0 (no straight on): the near-side turn is east (left) on a left-hand
    net, west (right) on a right-hand one; the zone's link index is that turn's."""
    from cosim.world.net_raster import light_links

    for lefthand, near_side_edge in ((True, "B0C0"), (False, "B0A0")):
        net_file = grid_net(tmp_path / f"g{lefthand}.net.xml", *(["--lefthand"] if lefthand else []))
        net = read_net(net_file)
        lane = next(l for l in net.getEdge("B1B0").getLanes() if l.allows("passenger"))
        links = {out.getEdge().getID(): idx for inl, out, idx in net.getTLS("B0").getConnections() if inl is lane}
        assert set(links) >= {"B0C0", "B0A0"}
        assert light_links(net, lefthand)[lane.getID()] == ("B0", links[near_side_edge])
        r = import_net(net_file, f"g{lefthand}", out_root=tmp_path / "out")
        zone = next(z for z in OccupancyGrid.load(r.map_dir).zones if z.name.endswith(lane.getID()))
        assert (zone.tls_id, zone.link_index) == ("B0", links[near_side_edge])


def test_a_gzipped_left_hand_net_and_the_osm_flag_on_the_command_line(tmp_path, monkeypatch, capsys):
    import gzip

    src = grid_net(tmp_path / "left.net.xml", "--lefthand")
    gz = tmp_path / "left.net.xml.gz"
    gz.write_bytes(gzip.compress(src.read_bytes()))
    r = import_net(gz, "leftgz", out_root=tmp_path / "out")
    assert r.traffic_side.lefthand and r.net_file.read_bytes() == src.read_bytes()  # gunzipped, as it is
    osm = write_straight_osm(tmp_path, 200.0, origin=TOKYO)
    code, out, _ = run_cli(monkeypatch, capsys, "import", "osm", str(osm), "--name", "tokyo",
                           "--out-root", str(tmp_path / "out"))
    assert code == 0 and "traffic: left-hand (the map's bounding box" in out and "Japan" in out
    code, out, _ = run_cli(monkeypatch, capsys, "import", "osm", str(osm), "--name", "tokyo", "--force",
                           "--out-root", str(tmp_path / "out"), "--righthand")
    assert code == 0 and "traffic: right-hand (--righthand given)" in out
    assert not net_is_lefthand(tmp_path / "out" / "sumo_nets" / "tokyo" / "tokyo.net.xml")
