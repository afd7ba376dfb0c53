"""What the bridge needs of the net, asked of the running SUMO (and the cached car lanes), not of its XML.

libsumo holds the whole net once it has started; parsing the same file again with sumolib cost
the master about 170 MB and 4 s on a 5 km x 5 km grid. The bridge needs little of it:

- the car edges where random trips can run (the largest strongly connected set, by length) and
  their lengths: the edges and lanes from the lane cache (:class:`~cosim.world.lane_network.LaneNetwork`),
  their links from ``lane.getLinks``, lengths from ``lane.getLength`` (SUMO's own figures);
- the crossings: for each, the sidewalk before and after it (:class:`~cosim.traffic.demand.CrossingWalk`,
  for persons that cross) and, per junction, the crossings' shapes and the walking areas beside them
  (:class:`CrossingsView`, for the ego's link facts).

Crossings and walking areas are told by SUMO's naming of a junction's internal edges
(``:<junction>_c<k>``, ``:<junction>_w<k>``), which netconvert and netedit both use.
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np

from cosim.traffic.demand import CrossingWalk
from cosim.world.lane_network import LaneNetwork
from cosim.world.net_lanes import LaneMatcher, largest_strong_component

_PED_EDGE = re.compile(r"^:(?P<junction>.+)_(?P<kind>[cw])\d+$")


def _lanes_of(api: Any, edge_id: str) -> list[str]:
    return [f"{edge_id}_{i}" for i in range(api.edge.getLaneNumber(edge_id))]


def _successor_edges(api: Any, edge_id: str) -> list[str]:
    """Edges a lane of ``edge_id`` links to, in SUMO's order, without repeats."""
    out: list[str] = []
    for lane in _lanes_of(api, edge_id):
        for link in api.lane.getLinks(lane):
            to_edge = api.lane.getEdgeID(link[0])
            if to_edge not in out:
                out.append(to_edge)
    return out


def trip_edges(api: Any, lanes: LaneNetwork) -> tuple[list[str], np.ndarray]:
    """(ids, lengths in m) of the car edges of the largest strongly connected set, in the net's order.

    An edge leads to another when a car lane of it links to a car lane of the other; an edge's
    length is its first lane's (sumolib's ``Edge.getLength``).
    """
    normal = [e for e, internal in enumerate(lanes.edge_ids) if not lanes.edge_internal[e]]
    if not normal:
        return [], np.zeros(0)
    ids = [lanes.edge_ids[e] for e in normal]
    index = {eid: i for i, eid in enumerate(ids)}
    # the edge (its place in ids) of each car lane, from the cached lanes: no SUMO call per link
    edge_of_car_lane = {lid: index.get(lanes.edge_ids[e]) for lid, e in zip(lanes.lane_ids, lanes.lane_edge.tolist())}
    rows, cols = [], []
    for i, e in enumerate(normal):
        reached = set()
        for row in lanes.lanes_of_edge(e):
            for link in api.lane.getLinks(lanes.lane_ids[int(row)]):
                j = edge_of_car_lane.get(link[0])
                if j is not None and j not in reached:
                    reached.add(j)
                    rows.append(i)
                    cols.append(j)
    lengths = np.array([api.lane.getLength(f"{eid}_0") for eid in ids], float)
    keep = largest_strong_component(len(ids), rows, cols, lengths)
    return [eid for eid, k in zip(ids, keep) if k], lengths[keep]


def lane_matcher(lanes: LaneNetwork) -> LaneMatcher:
    """The matcher of world points onto the car lanes of normal edges (the ego's SUMO route along a grid plan)."""
    segments = []
    for e, eid in enumerate(lanes.edge_ids):
        if lanes.edge_internal[e]:
            continue
        segments.append((eid, [lanes.shape(int(row)) for row in lanes.lanes_of_edge(e)]))
    return LaneMatcher.from_shapes(segments)


def car_lane_midpoints(lanes: LaneNetwork, at_most: int | None = None) -> np.ndarray:
    """(N, 2) the middle vertex of every car lane (the mean of a straight one's ends), internal ones too;
    with ``at_most``, of every k-th lane only (k = N // at_most), as ``mids[::k]`` of all would give."""
    n = len(lanes.lane_ids)
    every = max(1, n // at_most) if at_most else 1
    mids = []
    for row in range(0, n, every):
        shp = lanes.shape(row)
        mids.append(shp[len(shp) // 2] if len(shp) > 2 else shp.mean(axis=0))
    return np.asarray(mids, float).reshape(-1, 2)


class _Junction:
    """A junction's identity for :class:`CrossingsView` (compared with ``is``)."""

    def __init__(self, junction_id: str):
        self.id = junction_id

    def getID(self) -> str:  # noqa: N802 - sumolib's name
        return self.id


class _Edge:
    """A crossing, walking area or internal edge as the link watch reads it (a part of sumolib's Edge)."""

    def __init__(self, view: "CrossingsView", edge_id: str, function: str, junction: _Junction | None):
        self._view, self.id, self.function, self.junction = view, edge_id, function, junction

    def getID(self) -> str:  # noqa: N802
        return self.id

    def getFunction(self) -> str:  # noqa: N802
        return self.function

    def getFromNode(self) -> _Junction | None:  # noqa: N802
        return self.junction

    def getLanes(self) -> list["_Lane"]:  # noqa: N802
        return [_Lane(self._view, lane, self) for lane in _lanes_of(self._view.api, self.id)]

    def getIncoming(self) -> list["_Edge"]:  # noqa: N802
        return [self._view.edge(e) for e in self._view.incoming(self.id)]

    def getOutgoing(self) -> list["_Edge"]:  # noqa: N802
        return [self._view.edge(e) for e in _successor_edges(self._view.api, self.id)]


class _Lane:
    def __init__(self, view: "CrossingsView", lane_id: str, edge: _Edge):
        self._view, self.id, self.edge = view, lane_id, edge

    def getID(self) -> str:  # noqa: N802
        return self.id

    def getEdge(self) -> _Edge:  # noqa: N802
        return self.edge

    def getShape(self) -> list[tuple[float, float]]:  # noqa: N802
        return [tuple(p[:2]) for p in self._view.api.lane.getShape(self.id)]


class CrossingsView:
    """The part of a sumolib net the link watch reads (``getLane``, ``getEdges``), answered by a running SUMO.

    ``getEdges`` lists the crossings only: the watch looks among a net's edges for the crossings of
    a junction and nothing else. Walking areas and internal lanes are made on demand.
    """

    def __init__(self, api: Any):
        self.api = api
        self._junctions: dict[str, _Junction] = {}
        self._edges: dict[str, _Edge] = {}
        self._incoming: dict[str, list[str]] | None = None
        self.crossing_ids: list[str] = []
        self.walkingarea_ids: list[str] = []
        for eid in api.edge.getIDList():
            m = _PED_EDGE.match(eid)
            if m and api.edge.getFromJunction(eid) == m["junction"]:
                (self.crossing_ids if m["kind"] == "c" else self.walkingarea_ids).append(eid)
        self.crossing_ids.sort()

    def _junction(self, junction_id: str) -> _Junction:
        j = self._junctions.get(junction_id)
        if j is None:
            j = self._junctions[junction_id] = _Junction(junction_id)
        return j

    def edge(self, edge_id: str) -> _Edge:
        e = self._edges.get(edge_id)
        if e is None:
            m = _PED_EDGE.match(edge_id)
            junction = None
            if edge_id.startswith(":"):
                junction = self._junction(self.api.edge.getFromJunction(edge_id))
            if m and junction is not None and junction.id == m["junction"]:
                function = "crossing" if m["kind"] == "c" else "walkingarea"
            else:
                function = "internal" if edge_id.startswith(":") else ""
            e = self._edges[edge_id] = _Edge(self, edge_id, function, junction)
        return e

    def incoming(self, edge_id: str) -> list[str]:
        """Edges linking into ``edge_id`` among the pedestrian edges and the normal edges beside them."""
        if self._incoming is None:
            api, into = self.api, {}
            ped = set(self.crossing_ids) | set(self.walkingarea_ids)
            junctions = {api.edge.getFromJunction(e) for e in ped}
            sources = list(ped)
            for j in sorted(junctions):  # the sidewalks that lead onto the junction's walking areas
                sources += [e for e in api.junction.getIncomingEdges(j) if not e.startswith(":")]
            for src in sorted(set(sources)):
                for dst in _successor_edges(api, src):
                    into.setdefault(dst, []).append(src)
            self._incoming = into
        return list(self._incoming.get(edge_id, []))

    def getLane(self, lane_id: str) -> _Lane:  # noqa: N802
        return _Lane(self, lane_id, self.edge(self.api.lane.getEdgeID(lane_id)))

    def getEdges(self, withInternal: bool = True) -> list[_Edge]:  # noqa: N802, N803 - sumolib's signature
        return [self.edge(e) for e in self.crossing_ids] if withInternal else []

    def crossing_walks(self) -> list[CrossingWalk]:
        """(sidewalk before, sidewalk after) for each crossing, as :func:`~cosim.traffic.demand.crossing_walks`."""
        walks: list[CrossingWalk] = []
        for cid in self.crossing_ids:
            e = self.edge(cid)
            before = [w for w in e.getIncoming() if w.getFunction() == "walkingarea"]
            after = [w for w in e.getOutgoing() if w.getFunction() == "walkingarea"]
            if not before or not after:
                continue
            src = sorted((x.getID() for x in before[0].getIncoming() if not x.getFunction()))
            dst = sorted((x.getID() for x in after[0].getOutgoing() if not x.getFunction()))
            if src and dst:
                walks.append(CrossingWalk(cid, src[0], self.api.lane.getLength(f"{src[0]}_0"),
                                          dst[0], self.api.lane.getLength(f"{dst[0]}_0")))
        return walks
