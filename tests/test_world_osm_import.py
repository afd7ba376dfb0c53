"""OSM import: netconvert, rasterising the net into a grid with linked zones, georeference, lint, Overpass."""

from __future__ import annotations

import gzip
import http.server
import stat
import threading

import numpy as np
import pytest
from scipy import ndimage
from sumolib.geomhelper import positionAtShapeOffset
from typer.testing import CliRunner

from cosim.cli import app
from cosim.errors import CosimError
from cosim.world.codes import Code
from cosim.world.grid import OccupancyGrid
from cosim.world.osm import OsmError, clean_osm, import_osm, parse_bbox
from cosim.world.georef import (latlon_to_world, sumo_proj_latlon_to_world, sumo_proj_lonlat_to_xy,
                               sumo_proj_world_to_latlon, sumo_proj_xy_to_lonlat, world_to_latlon)
from cosim.world.net_lanes import largest_component_edges, read_net
from cosim.world.sumo_tools import NetconvertError

from sumo_helpers import CROSSROADS_NODES, local_to_latlon, write_crossroads_osm


@pytest.fixture(scope="module")
def crossroads(tmp_path_factory):
    root = tmp_path_factory.mktemp("osm_import")
    osm = write_crossroads_osm(root)
    return import_osm(osm, "crossroads", resolution_m=0.2, out_root=root / "out")


def test_authored_osm_import_writes_net_and_grid(crossroads):
    r = crossroads
    assert r.net_file.is_file() and r.net_file.name == "crossroads.net.xml"
    grid = OccupancyGrid.load(r.map_dir)
    assert grid.tiled                          # imports write tiles (read window by window)
    codes, zone_index = np.asarray(grid.codes), np.asarray(grid.zone_index)
    counts = np.bincount(codes.ravel(), minlength=8)
    assert np.array_equal(grid.code_counts(), counts)
    assert counts[Code.ROAD] > 50_000          # ~1.3 km of two-lane road at 0.2 m
    assert counts[Code.CROSSWALK] > 500       # crossings at the light and the mid-block one
    assert counts[Code.PERSON] == 0 and counts[Code.GPS_BREAKUP] == 0
    # every zone is where its code is and carries its links
    by_code = {c: [z for z in grid.zones if z.code == c] for c in (3, 4, 7)}
    net = read_net(r.net_file)
    assert len(by_code[3]) == 4                # one per approach of the signalised junction
    tls = net.getTLS("1")
    n_links = max(c[2] for c in tls.getConnections()) + 1
    for z in by_code[3]:
        assert z.tls_id == "1" and 0 <= z.link_index < n_links
        cells = zone_index == z.index
        assert cells.sum() > 20 and np.all(codes[cells] == Code.TRAFFIC_LIGHT)
    assert len(by_code[4]) == 1 and "101" in by_code[4][0].name   # the stop sign on way 101 eastbound
    # ... which SUMO traffic obeys too: the approach is the minor road of a priority_stop junction
    junction = net.getEdge("101").getToNode()
    assert junction.getType() == "priority_stop"
    for e in junction.getIncoming():
        for lane in e.getLanes():
            if lane.allows("passenger") and not e.getFunction():
                states = {c.getState() for c in lane.getOutgoing()}
                assert (states == {"s"}) == (e.getID() == "101"), (e.getID(), states)
    assert by_code[7] and all(abs(z.speed_limit_kmh - 10.0) < 0.1 for z in by_code[7])
    # lint figures
    assert r.lint.traffic_lights == 1 and r.lint.crossings >= 5
    assert r.lint.largest_component_share == pytest.approx(1.0)
    assert r.lint.dead_ends == 0


def test_georeference_is_exact_both_ways(crossroads):
    grid = OccupancyGrid.load(crossroads.map_dir)
    geo = grid.georeference
    assert geo["kind"] == "sumo_proj" and "+proj=utm" in geo["proj_parameter"]
    net = read_net(crossroads.net_file)
    # the signalised junction sits on OSM node 1
    lat, lon = local_to_latlon(*CROSSROADS_NODES[1][:2])
    xy = sumo_proj_lonlat_to_xy(geo, np.array([lon, lat]))
    jx, jy = net.getNode("1").getCoord()
    assert np.hypot(xy[0] - jx, xy[1] - jy) < 0.02
    # the same as sumolib's own conversion, and back again
    sx, sy = net.convertLonLat2XY(lon, lat)
    assert xy == pytest.approx([sx, sy], abs=1e-6)
    pts = np.array([[0.0, 0.0], [123.4, 56.7], [450.0, 300.0]])
    back = sumo_proj_lonlat_to_xy(geo, sumo_proj_xy_to_lonlat(geo, pts))
    assert np.abs(back - pts).max() < 1e-6
    latlon = sumo_proj_world_to_latlon(geo, pts)
    assert latlon[:, 0] == pytest.approx(sumo_proj_xy_to_lonlat(geo, pts)[:, 1])
    assert np.abs(sumo_proj_latlon_to_world(geo, latlon) - pts).max() < 1e-6
    # the generic georeference functions dispatch to the net's projection
    assert np.array_equal(world_to_latlon(geo, pts), latlon)
    assert np.abs(latlon_to_world(geo, latlon) - pts).max() < 1e-6


def test_grid_cells_match_the_net_frame(crossroads):
    """A lane centre in SUMO coordinates reads road in the grid: one frame, no conversion."""
    grid = OccupancyGrid.load(crossroads.map_dir)
    net = read_net(crossroads.net_file)
    for lane in net.getEdge("100#0").getLanes()[1:]:  # lane 0 is the sidewalk
        shape = np.asarray(lane.getShape())
        mid = shape.mean(axis=0)
        assert grid.lookup(mid) != Code.OFF_ROAD
    side = np.asarray(net.getEdge("100#0").getLanes()[0].getShape()).mean(axis=0)
    assert grid.lookup(side) == Code.OFF_ROAD  # sidewalks stay off-road


def _far_points_connected(grid: OccupancyGrid, net) -> float:
    """Distance between two far points of the car network that the grid's drivable cells connect."""
    labels, _ = ndimage.label(grid.drivable(), structure=np.ones((3, 3)))
    edges = largest_component_edges(net)
    mids = np.array([positionAtShapeOffset(l.getShape(), 0.5 * l.getLength()) for e in edges for l in e.getLanes()
                     if l.allows("passenger")])
    d = np.linalg.norm(mids[:, None] - mids[None], axis=-1)
    i, j = np.unravel_index(np.argmax(d), d.shape)
    li, lj = grid.lookup(mids[i], layer=labels), grid.lookup(mids[j], layer=labels)
    assert li != 0 and li == lj, "two far points of the road net are not connected in the grid"
    return float(d[i, j])


@pytest.mark.parametrize("stem", ["uce_quito", "montgomery_college_rockville"])
def test_shipped_extracts_import_and_are_plannable(osm_dir, tmp_path, stem):
    r = import_osm(osm_dir / f"{stem}.osm", stem, resolution_m=0.5, out_root=tmp_path)
    assert r.net_file.is_file() and (r.map_dir / "grid.json").is_file()
    assert r.lint.traffic_lights >= 1 and r.lint.crossings >= 10
    assert r.lint.largest_component_share > 0.6
    grid = OccupancyGrid.load(r.map_dir)
    light_zones = [z for z in grid.zones if z.code == Code.TRAFFIC_LIGHT]
    assert light_zones and all(z.tls_id and z.link_index is not None for z in light_zones)
    assert grid.code_counts()[Code.CROSSWALK] > 100
    assert _far_points_connected(grid, read_net(r.net_file)) > 400.0


def test_orphan_crossings_are_untagged(tmp_path):
    osm = tmp_path / "o.osm"
    osm.write_text('<osm version="0.6"><node id="1" lat="0" lon="0"/><node id="2" lat="0" lon="0.001"/>'
                   '<node id="3" lat="0.001" lon="0"><tag k="highway" v="crossing"/></node>'
                   '<way id="9"><nd ref="1"/><nd ref="2"/><tag k="highway" v="residential"/></way>'
                   '<way id="8"><nd ref="3"/><nd ref="1"/><tag k="landuse" v="residential"/></way></osm>')
    info = clean_osm(osm, tmp_path / "c.osm")
    assert info.orphan_crossings_untagged == ["3"]
    assert 'v="crossing"' not in (tmp_path / "c.osm").read_text()


def test_crop_keeps_the_net_inside_the_extract_bounds(osm_dir, tmp_path):
    full = import_osm(osm_dir / "uce_quito.osm", "full", resolution_m=1.0, out_root=tmp_path)
    crop = import_osm(osm_dir / "uce_quito.osm", "crop", resolution_m=1.0, out_root=tmp_path, crop_to_bounds=True)
    assert crop.lint.car_edges < full.lint.car_edges
    assert crop.grid.width * crop.grid.height < 0.5 * full.grid.width * full.grid.height
    s, w, n, e = crop.cleaning.bounds
    corners = sumo_proj_lonlat_to_xy(crop.grid.georeference, np.array([[w, s], [e, n]]))
    xmin, ymin, xmax, ymax = crop.grid.bounds_xy_m
    margin = 150.0  # edges crossing the bounds are kept whole
    assert xmin > corners[0, 0] - margin and ymin > corners[0, 1] - margin
    assert xmax < corners[1, 0] + margin and ymax < corners[1, 1] + margin


def test_gzipped_extract_imports(tmp_path):
    osm = write_crossroads_osm(tmp_path)
    gz = tmp_path / "crossroads.osm.gz"
    gz.write_bytes(gzip.compress(osm.read_bytes()))
    r = import_osm(gz, "gz", resolution_m=0.5, out_root=tmp_path / "out")
    assert r.lint.traffic_lights == 1


def test_netconvert_failure_is_a_clear_error_and_writes_nothing(tmp_path):
    bad = tmp_path / "bad.osm"
    bad.write_text('<osm version="0.6"><node id="1" lat="0" lon="0"/></osm>')  # no roads at all
    with pytest.raises(NetconvertError) as e:
        import_osm(bad, "bad", out_root=tmp_path / "out")
    assert "netconvert" in str(e.value) and "log" in str(e.value)
    assert not (tmp_path / "out" / "sumo_nets" / "bad").exists()
    assert not (tmp_path / "out" / "maps" / "bad").exists()


def test_netconvert_crash_is_reported_with_its_signal(tmp_path, monkeypatch):
    fake = tmp_path / "netconvert"
    fake.write_text("#!/bin/sh\necho 'Loading types...'\nkill -SEGV $$\n")
    fake.chmod(fake.stat().st_mode | stat.S_IEXEC)
    import cosim.world.sumo_tools as sn
    monkeypatch.setattr(sn, "sumo_binary", lambda name: fake)
    osm = write_crossroads_osm(tmp_path)
    with pytest.raises(NetconvertError, match=r"crashed \(signal 11\)[\s\S]*Loading types"):
        import_osm(osm, "crash", out_root=tmp_path / "out")
    assert not (tmp_path / "out" / "sumo_nets" / "crash").exists()


def test_not_an_osm_file(tmp_path):
    p = tmp_path / "x.osm"
    p.write_text("<html>nope</html>")
    with pytest.raises(OsmError, match="expected <osm>"):
        import_osm(p, "x", out_root=tmp_path)
    with pytest.raises(OsmError, match="not found"):
        import_osm(tmp_path / "missing.osm", "x", out_root=tmp_path)
    with pytest.raises(OsmError, match="plain folder name"):
        import_osm(p, "../evil", out_root=tmp_path)
    pbf = tmp_path / "x.osm.pbf"
    pbf.write_bytes(b"\x00\x00\x00\x0dOSMHeader")
    with pytest.raises(OsmError, match="osmium cat x.osm.pbf -o x.osm"):
        import_osm(pbf, "x", out_root=tmp_path)


def test_bbox_parsing():
    assert parse_bbox("38.73,-9.14,38.74,-9.13") == (38.73, -9.14, 38.74, -9.13)
    for bad in ("1,2,3", "38.74,-9.14,38.73,-9.13", "a,b,c,d", "0,0,1,1"):
        with pytest.raises(OsmError):
            parse_bbox(bad)


def test_cli_bbox_download_from_a_local_overpass(tmp_path):
    """`--bbox` POSTs an Overpass query; a loopback server stands in for the API."""
    body = write_crossroads_osm(tmp_path).read_bytes()
    seen: list[bytes] = []

    class Handler(http.server.BaseHTTPRequestHandler):
        def do_POST(self):  # noqa: N802 - http.server API
            seen.append(self.rfile.read(int(self.headers["Content-Length"])))
            self.send_response(200)
            self.send_header("Content-Type", "application/osm3s+xml")
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *args):
            pass

    server = http.server.HTTPServer(("127.0.0.1", 0), Handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        url = f"http://127.0.0.1:{server.server_address[1]}/api/interpreter"
        dest = tmp_path / "dl" / "area.osm"
        res = CliRunner().invoke(app, ["import", "osm", str(dest), "--name", "dl", "--bbox",
                                       "38.735,-9.142,38.738,-9.136", "--overpass-url", url,
                                       "--out-root", str(tmp_path / "out"), "--resolution", "0.5"])
        assert res.exit_code == 0, res.output
    finally:
        server.shutdown()
    assert seen and b"38.735" in seen[0] and b"-9.142" in seen[0]
    assert dest.read_bytes() == body
    assert (tmp_path / "out" / "sumo_nets" / "dl" / "dl.net.xml").is_file()
    assert "largest connected component: 100.0 %" in res.output
    assert "traffic lights: 1" in res.output


def test_cli_reports_a_bad_bbox(tmp_path):
    res = CliRunner().invoke(app, ["import", "osm", str(tmp_path / "a.osm"), "--name", "a", "--bbox", "1,2"])
    assert res.exit_code != 0
    assert isinstance(res.exception, CosimError) and "south,west,north,east" in str(res.exception)


def test_cli_speed_zone_threshold(osm_dir, tmp_path):
    """Campus service roads are 20 km/h in SUMO's typemap: below 25 km/h they become speed zones."""
    res = CliRunner().invoke(app, ["import", "osm", str(osm_dir / "uce_quito.osm"), "--name", "q", "--resolution", "1.0",
                                   "--speed-zone-below", "25", "--out-root", str(tmp_path)])
    assert res.exit_code == 0, res.output
    grid = OccupancyGrid.load(tmp_path / "maps" / "q")
    speed = [z for z in grid.zones if z.code == Code.SPEED_LIMIT]
    assert len(speed) > 50 and all(abs(z.speed_limit_kmh - 20.0) < 0.1 for z in speed)
