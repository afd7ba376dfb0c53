"""OpenStreetMap extract -> SUMO net (netconvert) -> occupancy grid, plus an optional Overpass download.

The net is built with sidewalks, crossings (guessed and from OSM) and guessed signals; campus
service roads are opened to cars. Before netconvert the extract is cleaned of what is known to
crash it (``highway=crossing`` nodes on no imported road: netconvert 1.28 segfaults on them with
``--osm.crossings``). OSM stop signs (``highway=stop``) become stop zones on the approach they
stand on. The grid keeps the net's projection (georeference kind ``sumo_proj``), so world metres
<-> lat/lon is exact.
"""

from __future__ import annotations

import gzip
import math
import time
import urllib.error
import urllib.parse
import urllib.request
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cosim.errors import CosimError
from cosim.world.georef import sumo_proj_lonlat_to_xy
from cosim.world.grid import OccupancyGrid
from cosim.world.import_staging import ImportTargets, record_lint, staged_build
from cosim.world.net_lanes import is_car_lane, net_georeference, read_net
from cosim.world.net_quality import NetLint
from cosim.world.net_raster import RasterOptions, rasterise_net
from cosim.world.lane_widening import min_car_lane_width_m, narrow_car_lanes, widening_patch_xml
from cosim.world.sumo_tools import run_netconvert, sumo_home

OVERPASS_URL = "https://overpass-api.de/api/interpreter"
OSM_SUFFIXES = (".osm", ".osm.xml", ".xml", ".osm.gz", ".osm.xml.gz")

#: Campus roads: OSM service roads (campus drives, parking aisles) open to cars, which SUMO's default
#: typemap reserves for delivery vehicles.
CAMPUS_TYPES_XML = """<types>
    <type id="highway.service" numLanes="1" speed="5.56" priority="1" oneway="false"
          allow="passenger delivery pedestrian bicycle"/>
</types>
"""

#: The netconvert options of every OSM import (fixed, so results compare between runs).
NETCONVERT_OSM_OPTIONS = (
    "--sidewalks.guess", "--crossings.guess", "--tls.guess-signals",
    "--osm.sidewalks", "--osm.crossings",
    "--geometry.remove", "--junctions.join", "--remove-edges.isolated",
    "--keep-edges.by-vclass", "passenger,pedestrian",
    "--tls.default-type", "static",
    "--output.street-names",
)

#: The largest OSM XML read (after gunzip), MB: a campus extract is a few MB, and the XML tree takes about
#: ten times its size in memory; a 2 MB gzip bomb once unpacked to 4.3 GB. `cosim import osm --max-osm-mb` raises it.
MAX_OSM_XML_MB = 256.0

#: A stop sign applies to the junction at most this far ahead of it.
STOP_SIGN_REACH_M = 30.0


class OsmError(CosimError):
    """A bad OSM input, bbox or download."""


# --------------------------------------------------------------------------- reading and cleaning
def _open_osm_text(path: Path, max_xml_mb: float = MAX_OSM_XML_MB) -> bytes:
    """The OSM XML of ``path`` (gunzipped), refused beyond ``max_xml_mb`` before more than that is held."""
    cap = int(max_xml_mb * 1e6)

    def too_big(what: str) -> OsmError:
        return OsmError(f"{path}: {what} more than {max_xml_mb:g} MB of OSM XML, the import's cap (the XML "
                        "tree needs about ten times that in memory); crop the extract, or raise the cap with "
                        "`cosim import osm ... --max-osm-mb N` if the machine has the memory")

    try:
        with path.open("rb") as f:
            gzipped = f.read(2) == b"\x1f\x8b"
            if not gzipped:
                if path.stat().st_size > cap:
                    raise too_big("the file holds")
                f.seek(0)
                return f.read()
    except OSError as e:
        raise OsmError(f"cannot read OSM file {path}: {e}") from e
    try:
        with gzip.open(path, "rb") as g:
            raw = g.read(cap + 1)      # never more than the cap (+1 byte to tell) in memory
    except (OSError, EOFError) as e:  # EOFError: a truncated download
        raise OsmError(f"{path}: a broken gzip file ({e}); download or compress it again") from e
    if len(raw) > cap:
        raise too_big("it unpacks to")
    return raw


@dataclass
class OsmCleaning:
    """What :func:`clean_osm` changed and found."""

    nodes: int = 0
    ways: int = 0
    orphan_crossings_untagged: list[str] = field(default_factory=list)
    #: OSM stop signs: (node id, lon, lat)
    stop_signs: list[tuple[str, float, float]] = field(default_factory=list)
    bounds: tuple[float, float, float, float] | None = None  # minlat, minlon, maxlat, maxlon


def clean_osm(src: Path, dst: Path, max_xml_mb: float = MAX_OSM_XML_MB) -> OsmCleaning:
    """Write a netconvert-safe copy of an OSM XML extract (.osm, .osm.xml, .osm.gz) to ``dst``.

    ``highway=crossing`` tags on nodes that lie on no highway way are removed (they crash netconvert
    with ``--osm.crossings``); stop signs and bounds are collected. XML beyond ``max_xml_mb`` is refused.
    """
    raw = _open_osm_text(src, max_xml_mb)
    try:
        root = ET.fromstring(raw)
    except ET.ParseError as e:
        raise OsmError(f"{src}: not valid OSM XML ({e}); expected an OSM API or Overpass XML export") from e
    if root.tag != "osm":
        raise OsmError(f"{src}: root element is <{root.tag}>, expected <osm>")
    info = OsmCleaning()
    on_highway: set[str] = set()
    for way in root.iter("way"):
        info.ways += 1
        if any(t.get("k") == "highway" for t in way.findall("tag")):
            on_highway.update(nd.get("ref") for nd in way.findall("nd"))
    for node in root.iter("node"):
        info.nodes += 1
        tags = {t.get("k"): t for t in node.findall("tag")}
        hw = tags.get("highway")
        if hw is None:
            continue
        nid = node.get("id")
        if hw.get("v") == "crossing" and nid not in on_highway:
            node.remove(hw)
            info.orphan_crossings_untagged.append(nid)
        elif hw.get("v") == "stop" and nid in on_highway:
            info.stop_signs.append((nid, float(node.get("lon")), float(node.get("lat"))))
    b = root.find("bounds")
    if b is not None:
        try:
            info.bounds = (float(b.get("minlat")), float(b.get("minlon")), float(b.get("maxlat")), float(b.get("maxlon")))
        except (TypeError, ValueError):
            info.bounds = None
    if info.nodes == 0:
        raise OsmError(f"{src}: the extract has no nodes (empty download or wrong bbox?)")
    ET.ElementTree(root).write(dst, encoding="utf-8", xml_declaration=True)
    return info


# --------------------------------------------------------------------------- Overpass download
def parse_bbox(text: str) -> tuple[float, float, float, float]:
    """'south,west,north,east' (degrees) -> a checked tuple."""
    try:
        s, w, n, e = (float(v) for v in text.split(","))
    except ValueError:
        raise OsmError(f"--bbox {text!r}: expected four numbers south,west,north,east in degrees") from None
    if not (-90 <= s < n <= 90 and -180 <= w < e <= 180):
        raise OsmError(f"--bbox {text!r}: need -90 <= south < north <= 90 and -180 <= west < east <= 180")
    if (n - s) * (e - w) > 0.01:
        raise OsmError(f"--bbox {text!r}: larger than 0.01 square degrees; Overpass would refuse it, use a smaller box")
    return s, w, n, e


def overpass_query(bbox: tuple[float, float, float, float]) -> str:
    s, w, n, e = bbox
    return (f"[out:xml][timeout:120];(nwr({s},{w},{n},{e}););(._;>;);out meta;")


def download_overpass(bbox: tuple[float, float, float, float], dest: Path, *, url: str = OVERPASS_URL,
                      timeout_s: float = 180.0) -> Path:
    """Fetch the OSM data inside ``bbox`` from an Overpass API endpoint into ``dest`` (atomically)."""
    data = urllib.parse.urlencode({"data": overpass_query(bbox)}).encode()
    req = urllib.request.Request(url, data=data, headers={"User-Agent": "gnc-cosim/0.1 (OSM import)"})
    try:
        with urllib.request.urlopen(req, timeout=timeout_s) as r:
            body = r.read()
    except urllib.error.HTTPError as e:
        raise OsmError(f"Overpass download from {url} failed: HTTP {e.code} {e.reason}") from e
    except (urllib.error.URLError, OSError) as e:
        raise OsmError(f"Overpass download from {url} failed: {e}; are you online? "
                       "(or download the extract yourself and pass the file)") from e
    if b"<osm" not in body[:2000]:
        raise OsmError(f"Overpass at {url} did not return OSM XML: {body[:300]!r}")
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = dest.with_name(dest.name + ".part")
    tmp.write_bytes(body)
    tmp.replace(dest)
    return dest


# --------------------------------------------------------------------------- stop signs
def stop_sign_edges(net, stops_lonlat: list[tuple[str, float, float]]) -> list:
    """Car edges that approach, within :data:`STOP_SIGN_REACH_M`, the junction an OSM stop sign guards."""
    geo = net_georeference(net)
    if geo is None or not stops_lonlat:
        return []
    edges: dict[str, Any] = {}
    xy = sumo_proj_lonlat_to_xy(geo, np.array([[lon, lat] for _, lon, lat in stops_lonlat]))
    for x, y in xy:
        best = None
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # sumolib's note that rtree is absent (a brute-force search is fine here)
            near = net.getNeighboringEdges(float(x), float(y), r=15.0)
        for edge, dist in near:
            if edge.getFunction() or not any(is_car_lane(l) for l in edge.getLanes()):
                continue
            if len(edge.getToNode().getIncoming()) + len(edge.getToNode().getOutgoing()) < 5:
                continue  # not a junction (two-way road end or a plain bend)
            tx, ty = edge.getToNode().getCoord()
            ahead = float(np.hypot(tx - x, ty - y))
            if ahead <= STOP_SIGN_REACH_M and (best is None or ahead + dist < best[0]):
                best = (ahead + dist, edge)
        if best is not None and best[1].getToNode().getType() != "traffic_light":
            edges[best[1].getID()] = best[1]
    return [edges[k] for k in sorted(edges)]


def stop_patch_xml(edges: list) -> tuple[str, str]:
    """netconvert patches (nodes, edges) making each stop approach the minor road of a priority_stop junction."""
    nodes = sorted({e.getToNode().getID() for e in edges})
    nod = "<nodes>\n" + "".join(f'    <node id="{n}" type="priority_stop"/>\n' for n in nodes) + "</nodes>\n"
    edg = "<edges>\n" + "".join(f'    <edge id="{e.getID()}" priority="0"/>\n' for e in edges) + "</edges>\n"
    return nod, edg


# --------------------------------------------------------------------------- import
@dataclass
class OsmImportResult:
    name: str
    net_file: Path
    map_dir: Path
    grid: OccupancyGrid
    lint: NetLint
    netconvert_s: float
    raster_s: float
    total_s: float
    cleaning: OsmCleaning
    netconvert_warnings: int = 0

    def report_lines(self) -> list[str]:
        g = self.grid
        counts = g.code_counts()
        kinds = {3: "light", 4: "stop", 7: "speed"}
        zone_counts = ", ".join(f"{sum(1 for z in g.zones if z.code == c)} {n}" for c, n in kinds.items())
        return [
            f"net:  {self.net_file}  (netconvert {self.netconvert_s:.2f} s, {self.netconvert_warnings} warnings)",
            f"grid: {self.map_dir}  {g.width} x {g.height} cells at {g.resolution_m} m "
            f"(rasterised in {self.raster_s:.2f} s); road {counts[1]}, crosswalk {counts[2]}, light {counts[3]}, "
            f"stop {counts[4]}, speed {counts[7]} cells; zones: {zone_counts}",
            *("lint: " + s for s in self.lint.lines()),
            f"cleaned: {len(self.cleaning.orphan_crossings_untagged)} orphan crossing node(s) untagged, "
            f"{len(self.cleaning.stop_signs)} OSM stop sign(s)",
            f"total {self.total_s:.2f} s",
        ]


def check_osm_path(path: Path) -> Path:
    path = Path(path)
    if not path.is_file():
        raise OsmError(f"OSM file {path} not found (give an .osm, .osm.xml or .osm.gz extract, or --bbox to download)")
    if path.name.lower().endswith(".pbf"):
        raise OsmError(f"{path}: SUMO's netconvert reads OSM XML, not PBF; convert it first, e.g. "
                       f"`osmium cat {path.name} -o {path.name[:-4]}.osm` (osmium-tool), then import the .osm")
    if not path.name.lower().endswith(OSM_SUFFIXES):
        raise OsmError(f"{path}: unknown OSM file type; expected one of {', '.join(OSM_SUFFIXES)}")
    return path


def import_osm(osm_file: str | Path, name: str, *, resolution_m: float = 0.2, out_root: str | Path | None = None,
               crop_to_bounds: bool = False, raster: RasterOptions | None = None,
               max_xml_mb: float = MAX_OSM_XML_MB) -> OsmImportResult:
    """OSM extract -> ``<root>/sumo_nets/NAME/NAME.net.xml`` and ``<root>/maps/NAME/`` (grid with linked zones).

    ``out_root`` defaults to the project root. Both folders are built aside and moved into place only
    when everything succeeded. An extract of more than ``max_xml_mb`` of XML (after gunzip) is refused.
    """
    t0 = time.perf_counter()
    targets = ImportTargets.under(name, out_root, error=OsmError)
    src = check_osm_path(Path(osm_file))
    home = sumo_home()
    with staged_build(targets) as build:
        tmp = build.folder
        clean_src = tmp / "clean.osm.xml"
        cleaning = clean_osm(src, clean_src, max_xml_mb)
        types = tmp / "campus.typ.xml"
        types.write_text(CAMPUS_TYPES_XML)
        args = ["--osm-files", str(clean_src),
                "--type-files", f"{home / 'data' / 'typemap' / 'osmNetconvert.typ.xml'},{types}",
                *NETCONVERT_OSM_OPTIONS]
        if crop_to_bounds:
            if cleaning.bounds is None:
                raise OsmError(f"{src}: no <bounds> element to crop to; drop --crop")
            s, w, n, e = cleaning.bounds
            args += ["--keep-edges.in-geo-boundary", f"{w},{s},{e},{n}"]
        net_build = build.net_file
        t_nc = time.perf_counter()
        log = run_netconvert(args, net_build, what=f"net of {src.name}")
        net = read_net(net_build)
        stops = stop_sign_edges(net, cleaning.stop_signs)
        if stops:  # second pass: SUMO traffic stops where the OSM stop signs stand
            nod_xml, edg_xml = stop_patch_xml(stops)
            (tmp / "stops.nod.xml").write_text(nod_xml)
            (tmp / "stops.edg.xml").write_text(edg_xml)
            first = tmp / "first.net.xml"
            net_build.replace(first)
            log += run_netconvert(["-s", str(first), "--node-files", str(tmp / "stops.nod.xml"),
                                   "--edge-files", str(tmp / "stops.edg.xml")], net_build,
                                  what=f"net of {src.name} with its stop signs",
                                  header_options=[*args, "then", "stop-sign patch (priority_stop)"])
            net = read_net(net_build)
        min_width = math.ceil(min_car_lane_width_m() * 100.0 - 1e-9) / 100.0  # netconvert writes centimetres
        narrow = narrow_car_lanes(net, min_width)
        if narrow:  # third pass: OSM width tags narrower than the car needs, widened to exactly that
            (tmp / "widen.edg.xml").write_text(widening_patch_xml(narrow, min_width))
            before = tmp / "before_widening.net.xml"
            net_build.replace(before)
            log += run_netconvert(["-s", str(before), "--edge-files", str(tmp / "widen.edg.xml")], net_build,
                                  what=f"net of {src.name} with its narrow car lanes widened",
                                  header_options=[*args, "then", f"car lanes widened to {min_width:.3f} m"])
            net = read_net(net_build)
        netconvert_s = time.perf_counter() - t_nc
        build.write_netconvert_log(log)
        t_r = time.perf_counter()
        opt = raster or RasterOptions()
        opt.resolution_m = resolution_m
        # every OSM stop sign is a stop zone, also where SUMO needs no stop state (no crossing traffic)
        opt.stop_lanes = sorted(set(opt.stop_lanes) | {l.getID() for e in stops for l in e.getLanes()
                                                       if is_car_lane(l)})
        grid = rasterise_net(net, opt, name=name, source={
            "kind": "osm", "file": src.name, "net": f"sumo_nets/{name}/{name}.net.xml",
            "netconvert_options": list(NETCONVERT_OSM_OPTIONS) + (["--keep-edges.in-geo-boundary"] if crop_to_bounds else []),
            "attribution": "(c) OpenStreetMap contributors, ODbL"}, tiles_dir=build.map_dir)
        lint = record_lint(grid, net, lanes_widened=len(narrow), widened_to_m=min_width)
        grid.save(build.map_dir)
        raster_s = time.perf_counter() - t_r
        build.write_record({
            "source": src.name, "lint": lint.to_json(), "netconvert_s": round(netconvert_s, 3),
            "raster_s": round(raster_s, 3), "resolution_m": resolution_m,
            "orphan_crossings_untagged": cleaning.orphan_crossings_untagged,
            "stop_signs": [s[0] for s in cleaning.stop_signs],
            "attribution": "(c) OpenStreetMap contributors, ODbL"})
        build.publish()
    warnings = sum(1 for line in log.splitlines() if line.startswith("Warning"))
    return OsmImportResult(name=name, net_file=targets.net_file, map_dir=targets.map_dir,
                           grid=grid, lint=lint, netconvert_s=netconvert_s, raster_s=raster_s,
                           total_s=time.perf_counter() - t0, cleaning=cleaning, netconvert_warnings=warnings)
