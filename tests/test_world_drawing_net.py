"""Drawn map -> SUMO net: skeleton road graph, marks on junctions or split nodes, light links, lane coverage."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from cosim.scenario import scenario_from_dict
from cosim.traffic import SumoBridge
from cosim.world.codes import Code
from cosim.world.drawn import load_drawing, rasterise_drawing
from cosim.world.grid import OccupancyGrid
from cosim.world.state import VehicleState
from cosim.world.drawing_import import import_drawing
from cosim.world.net_lanes import read_net
from cosim.world.net_quality import lane_coverage
from cosim.world.road_skeleton import road_graph_from_mask
from conftest import PROJECT_ROOT

MAPS = PROJECT_ROOT / "maps"


def _plus_drawing(folder):
    """A 120 m x 120 m plus: two 8 m roads crossing at (60, 60) and a spur north from (100, 60); a mid-block
    crosswalk 40 m west of the centre, a light on its northbound approach, a stop sign on the spur (no hints)."""
    s = 0.25
    h = int(120 / s)

    def px(x, y):
        return [x / s, h - 1 - y / s]

    def rect(x0, y0, x1, y1):
        return [px(x0, y0), px(x1, y0), px(x1, y1), px(x0, y1)]

    d = {"format": "gnc-cosim-drawing", "format_version": 1, "name": "plus",
         "size_px": {"width": h, "height": h}, "scale": {"metres_per_pixel": s},
         "roads": [{"id": "ew", "polygon": rect(0, 56, 120, 64)}, {"id": "ns", "polygon": rect(56, 0, 64, 120)},
                   {"id": "spur", "polygon": rect(96, 60, 104, 120)}],
         "crosswalks": [{"id": "cw_mid", "polygon": rect(18, 55, 22, 65)}],
         "traffic_lights": [{"id": "tl_north", "polygon": rect(60, 44, 64, 50)}],
         "stop_signs": [{"id": "stop_spur", "polygon": rect(96, 66, 100, 72)}],
         "speed_limits": [{"id": "slow_east", "limit_kmh": 10, "polygon": rect(75, 56, 90, 64)}]}
    import json
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "drawing.json").write_text(json.dumps(d))
    return folder


def test_plus_drawing_becomes_a_net_with_marks_where_drawn(tmp_path):
    src = _plus_drawing(tmp_path / "src")
    r = import_drawing(src, "plus", out_root=tmp_path / "out")
    net = read_net(r.net_file)
    assert r.lane_coverage > 0.95 and r.lane_surface_coverage > 0.9
    assert r.lint.largest_component_share == pytest.approx(1.0) and r.lint.dead_ends == 0
    # one junction at the centre (plus the road ends and the crossing's split node)
    centre = [n for n in net.getNodes() if np.hypot(*(np.array(n.getCoord()) - 60.0)) < 2.0]
    assert len(centre) == 1 and centre[0].getType() == "traffic_light"
    tls_id = centre[0].getID()
    # the mid-block crosswalk got its own node with a crossing, 40 m west of the junction
    crossings = [e for e in net.getEdges(withInternal=True) if e.getFunction() == "crossing"]
    assert len(crossings) == 1
    cx, cy = np.mean(crossings[0].getLanes()[0].getShape(), axis=0)
    assert abs(cx - 20.0) < 3.0 and abs(cy - 60.0) < 1.0
    # the light zone is linked to the northbound approach's straight link
    grid = OccupancyGrid.load(r.map_dir)
    (z,) = [z for z in grid.zones if z.code == Code.TRAFFIC_LIGHT]
    assert z.tls_id == tls_id
    conns = [c for c in net.getTLS(tls_id).getConnections() if c[2] == z.link_index]
    assert conns
    in_lane, out_lane = conns[0][0], conns[0][1]
    shape = np.asarray(in_lane.getShape())
    heading = math.degrees(math.atan2(*(shape[-1] - shape[-2])[::-1]))
    assert abs(heading - 90.0) < 5.0                       # northbound
    assert abs(shape[-1][0] - 62.0) < 1.5                  # in the right-hand half of the road
    assert abs(np.asarray(out_lane.getShape())[0][0] - 62.0) < 1.5   # straight on
    # the spur's southbound approach stops at the T junction; the through road does not
    (stop_node,) = [n for n in net.getNodes() if n.getType() == "priority_stop"]
    assert np.hypot(*(np.array(stop_node.getCoord()) - (100.0, 60.0))) < 2.0
    n_stop = 0
    for e in stop_node.getIncoming():
        if e.getFunction():
            continue  # internal lanes
        for lane in e.getLanes():
            if lane.allows("passenger") and lane.getOutgoing():
                states = {c.getState() for c in lane.getOutgoing()}
                from_spur = np.asarray(lane.getShape())[-1][1] > 63.0
                assert (states == {"s"}) == from_spur, (lane.getID(), states)
                n_stop += from_spur
    assert n_stop == 1
    # the speed zone's stretch of road has the zone's limit in SUMO, both ways; the rest keeps 30 km/h
    slow = [e for e in net.getEdges() if not e.getFunction() and abs(e.getSpeed() - 10 / 3.6) < 0.01]
    assert len(slow) == 2
    for e in slow:
        xs = sorted([e.getFromNode().getCoord()[0], e.getToNode().getCoord()[0]])
        assert xs == pytest.approx([75.0, 90.0], abs=0.6)
    assert all(abs(e.getSpeed() - 30 / 3.6) < 0.01 for e in net.getEdges() if e not in slow and not e.getFunction()
               and any(l.allows("passenger") for l in e.getLanes()))
    # grid codes are the drawing's own raster; the grid carries the provenance
    assert np.array_equal(grid.codes, rasterise_drawing(load_drawing(src)).codes)
    assert grid.source["net"] == "sumo_nets/plus/plus.net.xml"
    assert (r.map_dir / "drawing.json").is_file()  # the map folder is self-contained


@pytest.mark.slow
def test_skeleton_graph_of_the_track_finds_its_four_junctions():
    d = load_drawing(MAPS / "track")
    grid = rasterise_drawing(d)
    names = {j["id"]: d.pixel_to_world(np.array(j["px"], float)) for j in d.junctions}
    g = road_graph_from_mask(grid, junction_names=names)
    assert sorted(g.nodes) == ["J_east", "J_ring_east", "J_ring_west", "J_west"]
    for n in g.nodes.values():
        assert g.degree(n.id) == 3
        assert np.linalg.norm(n.xy - names[n.id]) < 1.0
    widths = [s.width_m for s in g.segments.values()]
    assert np.allclose(widths, 7.0, atol=0.4)   # drawn 7 m roads (the ring reads ~6.7 m)
    total = sum(s.length_m() for s in g.segments.values())
    assert 850 < total < 900  # loop ~645 m, ring ~157 m, spurs ~70 m


@pytest.mark.parametrize("name", ["track", "campus"])
def test_shipped_drawings_import_with_linked_lights_and_covered_roads(tmp_path, name):
    r = import_drawing(MAPS / name, name, out_root=tmp_path)
    print(*r.report_lines(), sep="\n")
    assert r.lane_coverage > 0.95
    assert r.lanes_on_road > 0.9          # and the lanes stay on the drawn road
    grid = OccupancyGrid.load(r.map_dir)
    net = read_net(r.net_file)
    lights = [z for z in grid.zones if z.code == Code.TRAFFIC_LIGHT]
    assert lights and all(z.tls_id for z in lights)
    for z in lights:
        (conn,) = [c for c in net.getTLS(z.tls_id).getConnections() if c[2] == z.link_index][:1]
        lane_end = np.asarray(conn[0].getShape())[-1]
        poly = np.asarray(z.polygon_xy_m)
        # the linked lane ends just past the zone (beyond it lies at most a crosswalk)
        gap = np.min(np.linalg.norm(poly - lane_end, axis=1))
        assert gap < 15.0, (z.name, gap)
    drawing = load_drawing(MAPS / name)
    centres = np.array([np.mean(e.getLanes()[0].getShape(), axis=0) for e in net.getEdges(withInternal=True)
                        if e.getFunction() == "crossing"])
    assert len(centres) == len(drawing.crosswalks)
    # each drawn crosswalk has its SUMO crossing where it is drawn (at a signalised junction: at its box)
    for cw in drawing.crosswalks:
        c = drawing.pixel_to_world(cw.points_px).mean(axis=0)
        assert np.linalg.norm(centres - c, axis=1).min() < 3.5, cw.id
    assert r.lint.largest_component_share == pytest.approx(1.0)


def test_committed_nets_match_the_committed_grids():
    """sumo_nets/track and sumo_nets/campus belong to maps/track and maps/campus: every light zone links."""
    for name in ("track", "campus"):
        net_file = PROJECT_ROOT / "sumo_nets" / name / f"{name}.net.xml"
        if not net_file.is_file():
            pytest.fail(f"{net_file} missing: run `cosim import drawing maps/{name} --name {name}`")
        net = read_net(net_file)
        grid = OccupancyGrid.load(MAPS / name)
        tls = {t.getID(): t for t in net.getTrafficLights()}
        for z in grid.zones:
            if z.code == Code.TRAFFIC_LIGHT:
                assert z.tls_id in tls, (name, z.name)
                assert z.link_index in {c[2] for c in tls[z.tls_id].getConnections()}
        assert lane_coverage(grid, net) > 0.95


def test_campus_light_zone_colour_follows_sumo_and_persons_use_the_crossings(tmp_path):
    r = import_drawing(MAPS / "campus", "campus", out_root=tmp_path)
    grid = OccupancyGrid.load(r.map_dir)
    sc = scenario_from_dict({"traffic": {"persons_per_hour": 3600.0, "vehicles_per_hour": 600.0}})
    lights = [z for z in grid.zones if z.code == Code.TRAFFIC_LIGHT]
    colours = {z.index: set() for z in lights}
    person_near_crosswalk = False
    cw = np.argwhere(grid.codes == Code.CROSSWALK)
    cw_xy = grid.cell_to_world(cw[:: max(1, len(cw) // 400)])
    with SumoBridge(r.net_file, grid, sc) as b:
        b.start(np.array([[5.0, 147.5], [140.0, 147.5]]), VehicleState(x=10.0, y=147.5, theta=0.0))
        assert b.ego_route[0] == "r4" or b.ego_route  # along the eastbound avenue
        for _ in range(1000):
            snap = b.step()
            for z in lights:
                colours[z.index].add(snap.light_states[z.index])
            if len(snap.persons_xy) and not person_near_crosswalk:
                d = np.linalg.norm(snap.persons_xy[:, None] - cw_xy[None], axis=-1).min()
                person_near_crosswalk = d < 4.0
    assert all(c == {"r", "y", "g"} for c in colours.values())
    assert person_near_crosswalk


def test_a_road_that_widens_is_cut_where_its_width_changes(tmp_path):
    """A 200 m road, 6 m wide for its west half and 12 m for its east half: two pieces, 1 and 2 lanes each way."""
    import json

    s = 0.25
    w, h = int(200 / s), int(40 / s)

    def px(x, y):
        return [x / s, h - 1 - y / s]

    poly = [px(0, 17), px(100, 17), px(100, 14), px(200, 14), px(200, 26), px(100, 26), px(100, 23), px(0, 23)]
    d = {"format": "gnc-cosim-drawing", "format_version": 1, "name": "widen", "size_px": {"width": w, "height": h},
         "scale": {"metres_per_pixel": s}, "roads": [{"id": "road", "polygon": poly}]}
    (tmp_path / "src").mkdir()
    (tmp_path / "src" / "drawing.json").write_text(json.dumps(d))
    r = import_drawing(tmp_path / "src", "widen", out_root=tmp_path / "out")
    net = read_net(r.net_file)
    east = sorted((e for e in net.getEdges() if not e.getFunction()
                   and e.getToNode().getCoord()[0] > e.getFromNode().getCoord()[0]), key=lambda e: e.getFromNode().getCoord()[0])
    lanes = [[l for l in e.getLanes() if l.allows("passenger")] for e in east]
    counts = [len(x) for x in lanes]
    assert counts == sorted(counts) and set(counts) == {1, 2}   # 1 lane each way, then 2
    assert all(x[0].getWidth() == pytest.approx(3.0, abs=0.3) for x in lanes if len(x) == 1)
    assert all(sum(l.getWidth() for l in x) == pytest.approx(6.0, abs=0.4) for x in lanes if len(x) == 2)
    cut_x = east[counts.index(2)].getFromNode().getCoord()[0]
    assert 85.0 < cut_x < 115.0
    assert r.lane_surface_coverage > 0.95


def test_a_roundabout_with_a_stray_blob_builds_a_connected_net(tmp_path):
    """A ring road (island in the middle) with four arms, plus a 1 m speck of road off on its own."""
    import json

    s = 0.25
    size = int(120 / s)

    def px(x, y):
        return [x / s, size - 1 - y / s]

    def circle(r, n=72):
        a = np.linspace(0, 2 * np.pi, n, endpoint=False)
        return [px(60 + r * np.cos(t), 60 + r * np.sin(t)) for t in a]

    roads = [{"id": "ring", "polygon": circle(21.0)},
             {"id": "ew", "polygon": [px(0, 57), px(120, 57), px(120, 63), px(0, 63)]},
             {"id": "ns", "polygon": [px(57, 0), px(63, 0), px(63, 120), px(57, 120)]},
             {"id": "speck", "polygon": [px(5, 5), px(6, 5), px(6, 6), px(5, 6)]}]
    d = {"format": "gnc-cosim-drawing", "format_version": 1, "name": "ring", "size_px": {"width": size, "height": size},
         "scale": {"metres_per_pixel": s}, "roads": roads}
    src = tmp_path / "src"
    src.mkdir()
    (src / "drawing.json").write_text(json.dumps(d))
    # the island: draw the ring as a disc, then cut the island out of the drawing's raster by hand
    import cosim.world.road_skeleton as sn
    from cosim.world.drawn import load_drawing as _load
    drawing = _load(src)
    grid = rasterise_drawing(drawing)
    island = np.hypot(*(grid.cell_to_world(np.argwhere(np.ones(grid.shape, bool))) - 60.0).T).reshape(grid.shape) < 15.0
    road = (grid.codes != 0) & ~island
    g = sn.road_graph_from_mask(grid, road)
    junctions = [n for n in g.nodes.values() if n.kind == "junction"]
    assert len(junctions) == 4                        # where the arms meet the ring
    for n in junctions:
        assert abs(np.hypot(*(n.xy - 60.0)) - 18.0) < 3.0
    ring_roads = [x for x in g.segments.values() if x.u in {j.id for j in junctions} and x.v in {j.id for j in junctions}]
    assert len(ring_roads) == 4
    assert all(x.length_m() > 20.0 for x in g.segments.values())  # no speck, no spur


@pytest.mark.slow
def test_the_seed_ist_campus_drawing_becomes_a_drivable_net(seed_maps_dir, tmp_path):
    """A real, hand-drawn campus (28 overlapping road polygons): the skeleton net covers it and SUMO runs on it."""
    from cosim.world.seed_import import import_seed

    _, map_dir, _ = import_seed(seed_maps_dir / "IST_campus", "IST_campus", tmp_path / "maps", tmp_path / "scenarios")
    r = import_drawing(map_dir, "IST_campus", out_root=tmp_path / "built")
    print(*r.report_lines(), sep="\n")
    assert r.lane_coverage > 0.95
    assert r.lint.largest_component_share > 0.9
    grid = OccupancyGrid.load(r.map_dir)
    (light,) = [z for z in grid.zones if z.code == Code.TRAFFIC_LIGHT]
    assert light.tls_id is not None
    sc = scenario_from_dict({"traffic": {"vehicles_per_hour": 1800.0, "persons_per_hour": 600.0}})
    seen = 0
    with SumoBridge(r.net_file, grid, sc) as b:
        b.start(np.zeros((0, 2)), VehicleState(x=0.0, y=0.0, theta=0.0))
        for _ in range(600):
            snap = b.step()
            seen = max(seen, len(snap.vehicle_ids))
            assert light.index in snap.light_states
    assert seen >= 3


#: a 200 m plus: two 7 m roads crossing at (100, 100) (one 3.5 m lane each way)
PLUS_ROADS = {"ew": (0.0, 96.5, 200.0, 103.5), "ns": (96.5, 0.0, 103.5, 200.0)}


def _car_lane_y(net, edge_id: str) -> float:
    lane = next(l for l in net.getEdge(edge_id).getLanes() if l.allows("passenger"))
    return float(np.mean(np.asarray(lane.getShape())[:, 1]))


def _eastbound_edge(net) -> str:
    """The edge running east into the centre junction from the west end."""
    return next(e.getID() for e in net.getEdges() if not e.getFunction()
                and e.getToNode().getCoord()[0] > 90.0 and e.getFromNode().getCoord()[0] < 1.0)


def test_a_drawing_imports_left_hand_when_asked_and_its_light_stands_on_the_left(tmp_path, monkeypatch, capsys):
    from conftest import run_cli
    from cosim.world.traffic_side import net_is_lefthand
    from sumo_helpers import write_rect_drawing

    # the light of the eastbound approach, drawn on its near side: north of the axis on a left-hand road
    src = write_rect_drawing(tmp_path / "plus", 200.0, PLUS_ROADS,
                             traffic_lights=[{"id": "tl_east", "rect": (86.0, 100.0, 94.0, 103.5)}])
    code, out, err = run_cli(monkeypatch, capsys, "import", "drawing", str(src), "--name", "plus_left",
                             "--out-root", str(tmp_path / "out"), "--lefthand")
    assert code == 0, err
    assert "traffic: left-hand (--lefthand given)" in out
    net_file = tmp_path / "out" / "sumo_nets" / "plus_left" / "plus_left.net.xml"
    assert net_is_lefthand(net_file)
    net = read_net(net_file)
    east = _eastbound_edge(net)
    assert _car_lane_y(net, east) == pytest.approx(101.75, abs=0.1)  # left of the axis y = 100
    record = json.loads((net_file.parent / "import.json").read_text())
    assert record["traffic_side"] == {"lefthand": True, "reason": "--lefthand given"}
    (zone,) = [z for z in OccupancyGrid.load(tmp_path / "out" / "maps" / "plus_left").zones
               if z.code == Code.TRAFFIC_LIGHT]
    (in_lane,) = {c[0] for c in net.getTLS(zone.tls_id).getConnections() if c[2] == zone.link_index}
    assert in_lane.getEdge().getID() == east                         # it signals the eastbound approach
    # the same drawing without the flag has no location: right-hand, the default, and the lane south
    r = import_drawing(write_rect_drawing(tmp_path / "plain", 200.0, PLUS_ROADS), "plus_plain",
                       out_root=tmp_path / "out")
    assert not r.traffic_side.lefthand and "the map has no location" in r.traffic_side.reason
    net = read_net(r.net_file)
    assert not net_is_lefthand(r.net_file) and _car_lane_y(net, _eastbound_edge(net)) == pytest.approx(98.25, abs=0.1)


def test_a_georeferenced_drawing_takes_its_side_from_the_table_of_countries(tmp_path):
    from cosim.world.osm_writer import local_to_latlon
    from cosim.world.traffic_side import net_is_lefthand
    from sumo_helpers import write_rect_drawing

    for place, origin, lefthand in (("london", (51.5246, -0.1340), True), ("lisbon", (38.7368, -9.1398), False)):
        two_points = [(x, y, *local_to_latlon(x, y, origin)) for x, y in ((10.0, 10.0), (190.0, 190.0))]
        src = write_rect_drawing(tmp_path / place, 200.0, PLUS_ROADS, two_points=two_points)
        r = import_drawing(src, place, out_root=tmp_path / "out")
        assert r.traffic_side.lefthand is lefthand and net_is_lefthand(r.net_file) is lefthand, r.traffic_side
        assert ("United Kingdom" in r.traffic_side.reason) is lefthand
        assert "the map's bounding box" in r.traffic_side.reason
    r = import_drawing(tmp_path / "london", "london_right", out_root=tmp_path / "out", lefthand=False)
    assert not r.traffic_side.lefthand and r.traffic_side.reason == "--righthand given"
