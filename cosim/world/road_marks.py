"""Marks of a drawing placed on its road graph: crossings, traffic lights, stop signs and speed zones.

A mark near a junction goes to it; a farther one gets a split node of its own (a mid-block
crossing, or a signal / stop line just past the mark). Speed zones split their road where they
begin and end; long roads are cut into pieces. A mark stands on the near side of the traffic
it is for: the right of the direction of travel, or the left on a left-hand map (``lefthand``).
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from cosim.errors import CosimError
from cosim.world.polyline import point_at_fraction, project_point, straightest_point_near
from cosim.world.road_graph import RoadGraph, RoadSegment, split_segment

#: A mark farther than this from a junction (along its road) gets its own split node.
MARK_JUNCTION_REACH_M = 20.0
#: Roads longer than this are built as several edges.
MAX_EDGE_LENGTH_M = 100.0
#: A crosswalk farther than this from its junction box gets its own (split) node.
CROSSWALK_JUNCTION_GAP_M = 1.0
#: ... unless the junction is signalised and the gap is below this: then the junction's signal covers it.
TLS_CROSSWALK_GAP_M = 6.0


def _nearest_segment(graph: RoadGraph, p: np.ndarray) -> tuple[RoadSegment, float, float, np.ndarray]:
    """The road nearest ``p``: (segment, distance, arc length of the foot, foot point)."""
    best = None
    for seg in graph.segments.values():
        d, s, _, foot = project_point(seg.xy, p)
        if best is None or d < best[1]:
            best = (seg, d, s, foot)
    assert best is not None
    return best


def _near_side(tangent: np.ndarray, lefthand: bool) -> np.ndarray:
    """Unit normal of a road direction towards the side its traffic keeps to (right, or left)."""
    right = np.array([tangent[1], -tangent[0]])
    return -right if lefthand else right


def _approach(graph: RoadGraph, polygon_xy: np.ndarray, heading_deg: float | None,
              junction: str | None, lefthand: bool = False) -> tuple[RoadSegment, str, bool]:
    """The road a light/stop polygon lies on, the node it approaches, and whether that is u -> v.

    The polygon lies on the near side of the direction of travel (right; left when ``lefthand``).
    ``heading_deg`` (the approach direction, CCW from +x) overrides that guess when given.
    """
    c = np.asarray(polygon_xy, float).mean(axis=0)
    seg, _, s, foot = _nearest_segment(graph, c)
    _, _, i, _ = project_point(seg.xy, c)
    tangent = seg.xy[i + 1] - seg.xy[i]
    tangent = tangent / max(np.linalg.norm(tangent), 1e-9)
    if heading_deg is not None:
        h = math.radians(heading_deg)
        forward = float(np.dot(tangent, [math.cos(h), math.sin(h)])) > 0
    else:
        forward = float(np.dot(c - foot, _near_side(tangent, lefthand))) > 0
    target = seg.v if forward else seg.u
    if junction and junction in graph.nodes and junction in (seg.u, seg.v):
        target = junction
        forward = seg.v == junction
    return seg, target, forward


def place_marks(graph: RoadGraph, crosswalks: Sequence[np.ndarray], lights: Sequence[tuple[np.ndarray, float | None, str | None]],
                stops: Sequence[tuple[np.ndarray, float | None, str | None]],
                speed_zones: Sequence[tuple[np.ndarray, float]] = (), lefthand: bool = False) -> list[tuple[str, str]]:
    """Put crossings, signals, stop signs and speed zones on the graph; returns (node, directed edge) per light.

    A speed zone splits its road where the zone begins and ends; the piece between gets the limit.

    A mark within :data:`MARK_JUNCTION_REACH_M` of a junction goes to it; a farther one gets a split
    node (a mid-block crossing, or a signal / stop line just past the mark). ``lefthand``: the map
    drives on the left (a light or stop polygon stands left of its traffic).
    """
    def place(poly: np.ndarray, heading: float | None, junction: str | None) -> tuple[str, np.ndarray]:
        poly = np.asarray(poly, float)
        seg, node, forward = _approach(graph, poly, heading, junction, lefthand)
        named = junction is not None and node == junction
        if not named and (graph.nodes[node].kind == "end"
                          or _distance_along_to_node(seg, poly, node) > MARK_JUNCTION_REACH_M):
            node = _split_past(graph, seg, poly, forward)
        return node, poly.mean(axis=0)

    light_nodes = []
    for poly, heading, junction in lights:
        node, c = place(poly, heading, junction)
        graph.nodes[node].tls = True
        light_nodes.append((node, c))
    stop_nodes = []
    for poly, heading, junction in stops:
        node, c = place(poly, heading, junction)
        graph.nodes[node].stop = True
        stop_nodes.append((node, c))
    cross_at: list[tuple[str, np.ndarray, float]] = []
    for poly in crosswalks:
        poly = np.asarray(poly, float)
        c = poly.mean(axis=0)
        seg, _, s, _ = _nearest_segment(graph, c)
        depth = _polygon_depth_along(seg, poly)
        to_u, to_v = s, seg.length_m() - s
        near_node, gap = (seg.u, to_u) if to_u <= to_v else (seg.v, to_v)
        # SUMO puts a junction's crossings at the edge of its box. A signalised junction takes the
        # crosswalks near it (they get pedestrian phases); elsewhere a crosswalk drawn away from the
        # box gets its own node, where it is drawn
        box = max(0.5 * x.width_m for x in graph.segments.values() if near_node in (x.u, x.v))
        gap -= 0.5 * depth + box
        limit = TLS_CROSSWALK_GAP_M if graph.nodes[near_node].tls else CROSSWALK_JUNCTION_GAP_M
        if graph.nodes[near_node].kind == "end" or gap > limit:
            node = split_segment(graph, seg.id, c)
            graph.nodes[node].kind = "crossing"
            cross_at.append((node, c + 0.5 * depth * _tangent_at(graph, node, c), max(depth, 2.0)))
        else:
            cross_at.append((near_node, c, max(depth, 2.0)))

    for poly, limit_kmh in speed_zones:
        poly = np.asarray(poly, float)
        seg, _, _, _ = _nearest_segment(graph, poly.mean(axis=0))
        length = seg.length_m()
        ss = [project_point(seg.xy, p)[1] for p in poly]
        s0, s1 = max(min(ss), 0.0), min(max(ss), length)
        if s1 - s0 < 1.0:
            continue
        piece = seg.id
        if s1 < length - 0.5:
            split_segment(graph, piece, point_at_fraction(seg.xy, s1 / length))
            piece = f"{piece}a"
        if s0 > 0.5:
            cur = graph.segments[piece]
            split_segment(graph, piece, point_at_fraction(cur.xy, s0 / cur.length_m()))
            piece = f"{piece}b"
        graph.segments[piece].speed_mps = float(limit_kmh) / 3.6
    # long roads in pieces: netconvert offsets lanes from one centre line per edge, which fails on
    # long winding edges (lane shapes cut corners); pieces keep every lane on its road
    for sid in list(graph.segments):
        seg = graph.segments[sid]
        n = int(math.ceil(seg.length_m() / MAX_EDGE_LENGTH_M))
        piece = sid
        for k in range(1, n):
            cur = graph.segments[piece]
            split_segment(graph, piece, straightest_point_near(cur.xy, cur.length_m() / (n - k + 1)))
            piece = f"{piece}b"
    # edge ids only now: later splits rename roads
    for node, c, width in cross_at:
        graph.crossings.append((node, _edge_into(graph, node, c, lefthand).lstrip("-"), width))
    for node, c in stop_nodes:
        graph.stop_edges.add(_edge_into(graph, node, c, lefthand))
    return [(node, _edge_into(graph, node, c, lefthand)) for node, c in light_nodes]


def _tangent_at(graph: RoadGraph, node: str, near_xy: np.ndarray) -> np.ndarray:
    """Unit direction, away from ``node``, of a road leaving it (used to pick one side of a split node)."""
    seg = next(s for s in graph.segments.values() if s.u == node)
    d = seg.xy[1] - seg.xy[0]
    return d / max(float(np.linalg.norm(d)), 1e-9)


def _edge_into(graph: RoadGraph, node: str, near_xy: np.ndarray, lefthand: bool = False) -> str:
    """The directed SUMO edge id entering ``node`` on the road nearest ``near_xy`` (a loop's: the direction
    whose near side, right or left with ``lefthand``, ``near_xy`` is on)."""
    best = None
    for seg in graph.segments.values():
        if node not in (seg.u, seg.v):
            continue
        d, _, i, foot = project_point(seg.xy, near_xy)
        if best is None or d < best[0]:
            tangent = seg.xy[i + 1] - seg.xy[i]
            near_side = float(np.dot(near_xy - foot, _near_side(tangent, lefthand))) >= 0  # of u -> v
            if seg.u == seg.v:
                eid = seg.id if near_side else f"-{seg.id}"
            else:
                eid = seg.id if seg.v == node else f"-{seg.id}"
            best = (d, eid)
    if best is None:
        raise CosimError(f"internal: node {node} has no road")
    return best[1]


def _distance_along_to_node(seg: RoadSegment, poly: np.ndarray, node: str) -> float:
    """Gap between the polygon and ``node`` along the road (0 when the polygon touches it)."""
    ss = [project_point(seg.xy, p)[1] for p in poly]
    length = seg.length_m()
    return max(0.0, min(ss)) if node == seg.u else max(0.0, length - max(ss))


def _polygon_depth_along(seg: RoadSegment, poly: np.ndarray) -> float:
    """How far the polygon extends along the road."""
    ss = [project_point(seg.xy, p)[1] for p in poly]
    return float(max(ss) - min(ss))


def _split_past(graph: RoadGraph, seg: RoadSegment, poly: np.ndarray, forward: bool) -> str:
    """Split the road 1 m past the polygon in the direction of travel; returns the new node."""
    ss = [project_point(seg.xy, p)[1] for p in poly]
    length = seg.length_m()
    s_split = min(max(ss) + 1.0, length - 0.5) if forward else max(min(ss) - 1.0, 0.5)
    return split_segment(graph, seg.id, point_at_fraction(seg.xy, s_split / length))
