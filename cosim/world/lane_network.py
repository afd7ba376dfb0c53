"""The car lanes of a SUMO net as plain arrays, and SUMO's router over them.

:class:`LaneNetwork` is what lane-level guidance needs of a net and nothing
more: every lane a passenger car may use (normal and internal), its centre
line, width and speed, and every car connection with the internal lanes it
passes through a junction, and each edge's street name (what `cosim show` labels and
`cosim scenario new --from STREET` looks up). It is plain data (numpy arrays and lists), so the
master sends it to a guidance node by value: a node on another machine needs
no net file.

Routing is sumolib's Dijkstra (``Net.getOptimalPath`` with the passenger
class) on a sumolib net rebuilt from the arrays (:func:`routing_net`), not a
router of our own. Reading the net file stays in :mod:`.net_lanes`.
"""

from __future__ import annotations

import gc
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from cosim.world.net_lanes import CAR_VCLASS, is_car_lane, read_net


@dataclass
class LaneNetwork:
    """Car lanes and connections of a SUMO net (world frame = the net's frame, metres)."""

    SCHEMA_VERSION = 2  # 2: edge_names

    lane_ids: list[str]
    lane_edge: np.ndarray           # (L,) int, row of edge_ids
    lane_index: np.ndarray          # (L,) int, SUMO lane index on its edge (0 = rightmost)
    lane_width_m: np.ndarray        # (L,) float
    lane_speed_mps: np.ndarray      # (L,) float, the net's speed limit
    lane_length_m: np.ndarray       # (L,) float, SUMO's length (may differ from the shape's)
    lane_internal: np.ndarray       # (L,) bool, a junction's internal lane
    lane_point_start: np.ndarray    # (L+1,) int, lane k's centre line is points[start[k]:start[k+1]]
    points: np.ndarray              # (P, 2) float
    edge_ids: list[str]
    edge_internal: np.ndarray       # (E,) bool
    edge_names: list[str]           # (E,) the street's name (OSM names kept by netconvert), "" for none
    conn_from_lane: np.ndarray      # (C,) int, a normal car lane
    conn_to_lane: np.ndarray        # (C,) int, a normal car lane
    conn_dir: list[str]             # SUMO's direction: s, l, r, L, R, t (turnaround)
    conn_via_start: np.ndarray      # (C+1,) int, connection c's internal lanes are via_lanes[start[c]:start[c+1]]
    via_lanes: np.ndarray           # (V,) int, rows of lane_ids
    name: str = ""

    def shape(self, lane: int) -> np.ndarray:
        """The centre line of lane row ``lane`` ((n, 2) world m)."""
        return self.points[self.lane_point_start[lane]:self.lane_point_start[lane + 1]]

    def via(self, conn: int) -> np.ndarray:
        """The internal lanes (rows) connection ``conn`` passes, in driving order."""
        return self.via_lanes[self.conn_via_start[conn]:self.conn_via_start[conn + 1]]

    @cached_property
    def _edge_rows(self) -> dict[str, int]:
        return {e: i for i, e in enumerate(self.edge_ids)}

    def edge_row(self, edge_id: str) -> int:
        """Row of edge ``edge_id`` in edge_ids."""
        return self._edge_rows[edge_id]

    @cached_property
    def _lanes_by_edge(self) -> tuple[np.ndarray, np.ndarray]:
        """Lane rows sorted by edge row, then SUMO lane index, then row; and where each edge's run starts."""
        order = np.lexsort((self.lane_index, self.lane_edge))  # stable: rows in ascending order within a tie
        return order, np.searchsorted(self.lane_edge[order], np.arange(len(self.edge_ids) + 1))

    def lanes_of_edge(self, edge: int) -> np.ndarray:
        """Car lane rows of edge row ``edge``, by SUMO lane index."""
        order, start = self._lanes_by_edge
        return order[start[edge]:start[edge + 1]]


def load_lane_network(net_file) -> LaneNetwork:
    """The car lanes of a SUMO net file (:func:`.net_lanes.read_net` errors for a missing or broken one)."""
    from pathlib import Path

    return lane_network_from_net(read_net(net_file), name=Path(net_file).name.split(".")[0])


def lane_network_from_net(net, name: str = "") -> LaneNetwork:
    """The car lanes and connections of a sumolib net read with internal lanes (:func:`.net_lanes.read_net`)."""
    lane_rows: dict[str, int] = {}
    lane_ids, lane_edge, lane_index, widths, speeds, lengths, internal, starts, pts = [], [], [], [], [], [], [], [0], []
    edge_ids, edge_internal, edge_names = [], [], []
    for e in net.getEdges(withInternal=True):
        fn = e.getFunction()
        if fn not in ("", "internal"):
            continue
        lanes = [l for l in e.getLanes() if is_car_lane(l)]
        if not lanes:
            continue
        er = len(edge_ids)
        edge_ids.append(e.getID())
        edge_internal.append(fn == "internal")
        edge_names.append(e.getName() or "")
        for l in lanes:
            shp = np.asarray(l.getShape(), dtype=float)[:, :2]
            lane_rows[l.getID()] = len(lane_ids)
            lane_ids.append(l.getID())
            lane_edge.append(er)
            lane_index.append(l.getIndex())
            widths.append(l.getWidth())
            speeds.append(l.getSpeed())
            lengths.append(l.getLength())
            internal.append(fn == "internal")
            pts.append(shp)
            starts.append(starts[-1] + len(shp))
    c_from, c_to, c_dir, via_start, via = [], [], [], [0], []
    for lid, row in list(lane_rows.items()):
        if internal[row]:
            continue
        lane = net.getLane(lid)
        for c in lane.getOutgoing():
            to_id = c.getToLane().getID()
            if to_id not in lane_rows or not c.allows(CAR_VCLASS):
                continue
            chain = _via_chain(net, c.getViaLaneID(), lane_rows)
            if chain is None:
                continue
            c_from.append(row)
            c_to.append(lane_rows[to_id])
            c_dir.append(c.getDirection())
            via.extend(chain)
            via_start.append(len(via))
    return LaneNetwork(
        lane_ids=lane_ids, lane_edge=np.asarray(lane_edge, int), lane_index=np.asarray(lane_index, int),
        lane_width_m=np.asarray(widths, float), lane_speed_mps=np.asarray(speeds, float),
        lane_length_m=np.asarray(lengths, float), lane_internal=np.asarray(internal, bool),
        lane_point_start=np.asarray(starts, int),
        points=np.concatenate(pts) if pts else np.zeros((0, 2)), edge_ids=edge_ids,
        edge_internal=np.asarray(edge_internal, bool), edge_names=edge_names, conn_from_lane=np.asarray(c_from, int),
        conn_to_lane=np.asarray(c_to, int), conn_dir=c_dir, conn_via_start=np.asarray(via_start, int),
        via_lanes=np.asarray(via, int), name=name)


def _via_chain(net, via_id: str, lane_rows: dict[str, int]) -> list[int] | None:
    """Rows of the internal lanes from ``via_id`` on (a junction may split a connection in two); None if one is not a car lane."""
    chain: list[int] = []
    while via_id:
        if via_id not in lane_rows:
            return None
        chain.append(lane_rows[via_id])
        out = net.getLane(via_id).getOutgoing()
        via_id = out[0].getViaLaneID() if out else ""
    return chain


def routing_net(lanes: LaneNetwork, connection_usable: np.ndarray | None = None):
    """A sumolib net of the normal car edges and the usable connections, for sumolib's router.

    ``connection_usable`` (C,) bool leaves connections out (turnarounds too tight for the car).
    The lanes get no shapes: the router needs lengths only (shapes cost ~20 MB and 1 s on the 5 km grid).
    """
    gc_was_on = gc.isenabled()
    gc.disable()  # tens of thousands of long-lived objects: the collector's passes would more than double the time
    try:
        return _routing_net(lanes, connection_usable)
    finally:
        if gc_was_on:
            gc.enable()


def _routing_net(lanes: LaneNetwork, connection_usable: np.ndarray | None):
    from sumolib.net import Net

    net = Net()
    usable = np.ones(len(lanes.conn_from_lane), bool) if connection_usable is None else connection_usable
    node = _junction_nodes(lanes, usable)
    lane_obj = {}
    for er, eid in enumerate(lanes.edge_ids):
        if lanes.edge_internal[er]:
            continue
        edge = net.addEdge(eid, f"n{node[2 * er]}", f"n{node[2 * er + 1]}", 1, "", "")
        for row in lanes.lanes_of_edge(er):
            lane = net.addLane(edge, float(lanes.lane_speed_mps[row]), float(lanes.lane_length_m[row]),
                               float(lanes.lane_width_m[row]), allow=CAR_VCLASS)
            lane_obj[row] = lane
    for c in np.nonzero(usable)[0]:
        fl, tl = int(lanes.conn_from_lane[c]), int(lanes.conn_to_lane[c])
        a, b = lane_obj[fl], lane_obj[tl]
        net.addConnection(a.getEdge(), b.getEdge(), a, b, lanes.conn_dir[c], "", -1, -1, None, None, "M")
    return net


def _junction_nodes(lanes: LaneNetwork, usable: np.ndarray) -> list[int]:
    """Node number of each edge's start (2 e) and end (2 e + 1): an edge's end is the start of every edge it
    connects to. The router follows connections only; shared nodes keep the net small (one node a
    junction instead of two an edge: ~5 MB less on the 5 km grid)."""
    parent = list(range(2 * len(lanes.edge_ids)))

    def root(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    for c in np.nonzero(usable)[0]:
        a = root(2 * int(lanes.lane_edge[lanes.conn_from_lane[c]]) + 1)
        b = root(2 * int(lanes.lane_edge[lanes.conn_to_lane[c]]))
        if a != b:
            parent[a] = b
    return [root(a) for a in range(len(parent))]


def route_edges(net, from_edge: str, to_edge: str, from_pos_m: float, to_pos_m: float) -> list[str] | None:
    """Edge ids of sumolib's shortest passenger route from a position on one edge to one on another; None if none."""
    path, _ = net.getOptimalPath(net.getEdge(from_edge), net.getEdge(to_edge), vClass=CAR_VCLASS,
                                 fromPos=from_pos_m, toPos=to_pos_m)
    return None if path is None else [e.getID() for e in path]


#: a pose is in a lane whose direction is within this of its heading (rad)
LANE_HEADING_TOLERANCE_RAD = 1.0
#: poses are measured against the lanes in blocks of this many (bounds the work arrays) ...
_BLOCK = 64
#: ... and of at most this many pose-segment pairs (about 2 MB per work array)
_BLOCK_CELLS = 250_000


def lane_offsets_m(lanes: LaneNetwork, xy: np.ndarray, heading_rad: np.ndarray) -> np.ndarray:
    """Per pose, the distance to the centre line of the car lane it is in (internal lanes included).

    The lane it is in: the nearest car lane whose direction is within
    :data:`LANE_HEADING_TOLERANCE_RAD` of the heading (inf when no lane runs that way).
    """
    a_list, b_list = [], []
    for k in range(len(lanes.lane_ids)):
        shp = lanes.shape(k)
        if len(shp) >= 2:
            a_list.append(shp[:-1])
            b_list.append(shp[1:])
    a, b = np.concatenate(a_list), np.concatenate(b_list)
    d = b - a
    len2 = np.maximum(np.sum(d * d, axis=1), 1e-12)
    seg_heading = np.arctan2(d[:, 1], d[:, 0])
    xy = np.asarray(xy, float).reshape(-1, 2)
    heading_rad = np.asarray(heading_rad, float).reshape(-1)
    out = np.empty(len(xy))
    cos_max = np.cos(LANE_HEADING_TOLERANCE_RAD)
    block = max(1, min(_BLOCK, _BLOCK_CELLS // max(1, len(a))))  # a big net: fewer poses per block
    for i0 in range(0, len(xy), block):
        p = xy[i0:i0 + block, None, :]
        t = np.clip(np.sum((p - a) * d, axis=2) / len2, 0.0, 1.0)
        dist = np.hypot(*(a + t[..., None] * d - p).transpose(2, 0, 1))
        fits = np.cos(seg_heading[None, :] - heading_rad[i0:i0 + block, None]) >= cos_max
        out[i0:i0 + block] = np.where(fits, dist, np.inf).min(axis=1)
    return out
