"""Seeded routes on a SUMO net for lanes-mode benchmarks and tests: between random car lanes a SUMO route apart.

Routes are picked by distance and reachability only: a start and a goal at the middle of two random
normal car lanes (of lanes at least 10 m long) whose sumolib route is ``min_m``..``max_m`` long. Each
checkpoint has its lane's heading.

    from lane_routes import pick_routes, import_osm_campus
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from cosim.guidance.lane_route import LaneGraph, LaneSnap  # noqa: E402
from cosim.world.lane_network import LaneNetwork  # noqa: E402
from cosim.world.polyline import point_at_arc_length  # noqa: E402

#: the shipped OSM campuses
OSM_DIR = ROOT.parent / "shared" / "osm"


@dataclass(frozen=True)
class PickedRoute:
    start_xy: tuple[float, float]
    goal_xy: tuple[float, float]
    start_heading_rad: float
    goal_heading_rad: float
    route_m: float
    start_lane: str
    goal_lane: str


def _mid_snap(graph: LaneGraph, lane: int) -> LaneSnap:
    shp = graph.lanes.shape(lane)
    s = 0.5 * graph.shape_length_m[lane]
    p = point_at_arc_length(shp, s)
    q = point_at_arc_length(shp, s + 0.5)
    return LaneSnap(lane=lane, s_m=s, distance_m=0.0, xy=p, heading_rad=math.atan2(q[1] - p[1], q[0] - p[0]))


def pick_routes(lanes: LaneNetwork, graph: LaneGraph, seed: int, n: int, min_m: float,
                max_m: float, max_tries: int = 5000) -> list[PickedRoute]:
    """``n`` routes whose sumolib route length lies in [min_m, max_m], drawn with ``seed``."""
    rng = np.random.default_rng(seed)
    cands = [int(k) for k in np.nonzero(~lanes.lane_internal)[0] if graph.shape_length_m[k] >= 10.0]
    out: list[PickedRoute] = []
    for _ in range(max_tries):
        if len(out) == n:
            break
        a, b = (int(v) for v in rng.choice(cands, 2, replace=False))
        sa, sb = _mid_snap(graph, a), _mid_snap(graph, b)
        edges = graph.leg_edges(sa, sb)
        if edges is None:
            continue
        pieces, _, _, _ = graph.leg_geometry(edges, sa, sb)
        length = float(sum(np.hypot(*np.diff(p, axis=0).T).sum() for p in pieces))
        if min_m <= length <= max_m:
            out.append(PickedRoute(tuple(sa.xy), tuple(sb.xy), sa.heading_rad, sb.heading_rad, length,
                                   lanes.lane_ids[a], lanes.lane_ids[b]))
    return out


def import_osm_campus(osm_name: str, out_root: Path, name: str) -> tuple[Path, Path]:
    """Import a shipped OSM campus into ``out_root`` as ``cosim import osm`` does: (map folder, net file)."""
    from cosim.world.osm import import_osm

    map_dir = out_root / "maps" / name
    net_file = out_root / "sumo_nets" / name / f"{name}.net.xml"
    if not net_file.is_file():
        import_osm(OSM_DIR / osm_name, name, resolution_m=0.2, out_root=out_root)
    return map_dir, net_file
