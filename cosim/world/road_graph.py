"""The road graph of a drawn map: nodes (junctions, ends, mid-block splits) and two-way road
segments with centre lines and widths, as the skeleton builds them and marks place onto them.

Each segment becomes two SUMO edges (``id`` u -> v and ``-id`` v -> u) in road_plain_xml.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cosim.world.polyline import polyline_length, project_point

#: Lanes are at least this wide; a direction gets floor(half width / this) lanes.
MIN_LANE_WIDTH_M = 2.5
DRAWN_ROAD_SPEED_MPS = 30.0 / 3.6


@dataclass
class RoadNode:
    """A node of the road graph at ``xy`` (world metres), with its signal / stop flags."""

    id: str
    xy: np.ndarray
    #: 'junction' (3+ roads), 'end' (dead end), 'split' (a mid-block node for a light or stop),
    #: 'crossing' (a mid-block node for a crossing)
    kind: str = "junction"
    tls: bool = False
    stop: bool = False


@dataclass
class RoadSegment:
    """An undirected road between two nodes; SUMO gets ``id`` (u -> v) and ``-id`` (v -> u)."""

    id: str
    u: str
    v: str
    xy: np.ndarray          # (N, 2) centre line, world metres, from u to v
    width_m: float
    speed_mps: float = DRAWN_ROAD_SPEED_MPS

    @property
    def lanes_per_direction(self) -> int:
        return max(1, int(0.5 * self.width_m / MIN_LANE_WIDTH_M + 1e-6))

    @property
    def lane_width_m(self) -> float:
        return 0.5 * self.width_m / self.lanes_per_direction

    def length_m(self) -> float:
        return polyline_length(self.xy)


@dataclass
class RoadGraph:
    """Nodes and segments by id, plus the crossings and stop approaches placed on them."""

    nodes: dict[str, RoadNode] = field(default_factory=dict)
    segments: dict[str, RoadSegment] = field(default_factory=dict)
    #: (node id, segment id) pairs a crossing spans
    crossings: list[tuple[str, str, float]] = field(default_factory=list)
    #: directed SUMO edge ids whose approach must stop
    stop_edges: set[str] = field(default_factory=set)

    def degree(self, node_id: str) -> int:
        return sum((s.u == node_id) + (s.v == node_id) for s in self.segments.values())


def split_segment(graph: RoadGraph, sid: str, at_xy: np.ndarray, kind: str = "split") -> str:
    """Split road ``sid`` at the point nearest ``at_xy``; returns the new node's id."""
    seg = graph.segments.pop(sid)
    _, _, i, foot = project_point(seg.xy, at_xy)
    nid = f"{sid}_split"
    n = 0
    while nid in graph.nodes:
        n += 1
        nid = f"{sid}_split{n}"
    graph.nodes[nid] = RoadNode(nid, foot, kind)
    first = np.concatenate([seg.xy[: i + 1], [foot]])
    second = np.concatenate([[foot], seg.xy[i + 1:]])
    graph.segments[f"{sid}a"] = RoadSegment(f"{sid}a", seg.u, nid, first, seg.width_m, seg.speed_mps)
    graph.segments[f"{sid}b"] = RoadSegment(f"{sid}b", nid, seg.v, second, seg.width_m, seg.speed_mps)
    return nid
