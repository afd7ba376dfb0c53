"""Reading a SUMO net and what a car may use on it: car lanes and their bounds, the largest
connected set of car edges, the net's geo-projection, and matching a path onto lanes.

No OpenCV here: the traffic bridge reads its net through this module at run time.
World frame of a net-backed map = the SUMO net frame (x east, y north, metres).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from cosim.errors import CosimError

#: Road margin kept around the net's vehicle lanes in the grid.
GRID_MARGIN_M = 5.0
#: The vehicle class whose lanes are road.
CAR_VCLASS = "passenger"


def read_net(net_file: str | Path):
    """Read a SUMO net with sumolib, internal lanes, pedestrian connections and tls programs included."""
    import sumolib

    p = Path(net_file)
    if not p.is_file():
        raise CosimError(f"SUMO net {p} not found (build it with `cosim import osm|drawing ... --name NAME`)")
    try:
        return sumolib.net.readNet(str(p), withInternal=True, withPedestrianConnections=True,
                                   withPrograms=True)
    except Exception as e:  # sumolib raises plain exceptions for broken XML
        raise CosimError(f"{p}: not a readable SUMO net ({e})") from e


def is_car_lane(lane) -> bool:
    """May a passenger car use this sumolib lane?"""
    return lane.allows(CAR_VCLASS)


def car_edges(net, internal: bool = False) -> list:
    """Edges with a car lane (internal ones too when ``internal``); crossings and walking areas never."""
    out = []
    for e in net.getEdges(withInternal=internal):
        fn = e.getFunction()
        if fn in ("crossing", "walkingarea"):
            continue
        if fn == "internal" and not internal:
            continue
        if any(is_car_lane(l) for l in e.getLanes()):
            out.append(e)
    return out


def car_edge_bounds(net, margin_m: float = GRID_MARGIN_M) -> tuple[float, float, float, float]:
    """(xmin, ymin, xmax, ymax) of every vehicle lane, widened by ``margin_m``."""
    pts = [np.asarray(l.getShape()) for e in car_edges(net, internal=True) for l in e.getLanes()
           if is_car_lane(l)]
    if not pts:
        raise CosimError("the SUMO net has no lane a passenger car may use: nothing to drive on")
    allp = np.concatenate(pts)
    lo = allp.min(axis=0) - margin_m
    hi = allp.max(axis=0) + margin_m
    return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])


def largest_component_edges(net) -> list:
    """Vehicle edges of the largest strongly connected set (by length): where random trips can run."""
    edges = car_edges(net)
    if not edges:
        return []
    index = {e.getID(): i for i, e in enumerate(edges)}
    rows, cols = [], []
    for e in edges:
        for to_edge, conns in e.getOutgoing().items():
            if to_edge.getID() in index and any(is_car_lane(c.getFromLane()) and is_car_lane(c.getToLane())
                                                for c in conns):
                rows.append(index[e.getID()])
                cols.append(index[to_edge.getID()])
    keep = largest_strong_component(len(edges), rows, cols, np.array([e.getLength() for e in edges]))
    return [e for e, k in zip(edges, keep) if k]


def largest_strong_component(n: int, rows: list[int], cols: list[int], weights: np.ndarray) -> np.ndarray:
    """(n,) bool: the nodes of the strongly connected set of largest total weight (edges rows[i] -> cols[i])."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    adj = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n)).tocsr()
    _, labels = connected_components(adj, directed=True, connection="strong")
    best = int(np.argmax(np.bincount(labels, weights=np.asarray(weights, float))))
    return labels == best


def net_georeference(net) -> dict[str, Any] | None:
    """The net's projection as a grid georeference (kind "sumo_proj"), or None for a net without one."""
    loc = getattr(net, "_location", {}) or {}
    proj = loc.get("projParameter", "!")
    if not proj or proj == "!":
        return None
    off = [float(v) for v in loc.get("netOffset", "0,0").split(",")]
    return {
        "kind": "sumo_proj",
        "proj_parameter": proj,
        "net_offset_m": off,
        "conv_boundary_m": [float(v) for v in loc.get("convBoundary", "0,0,0,0").split(",")],
        "orig_boundary_deg": [float(v) for v in loc.get("origBoundary", "0,0,0,0").split(",")],
        "note": "world xy = projected(lon, lat) + net_offset_m (SUMO's netOffset)",
    }


class LaneMatcher:
    """Maps world points with headings onto the net's car lanes (vectorised nearest segment).

    Used to give the ego car a SUMO route along its planned path: each sample picks the nearest car
    lane whose direction agrees with the path's heading (within ``max_heading_error_rad``).
    """

    def __init__(self, net, max_heading_error_rad: float = 1.0, max_distance_m: float = 8.0):
        self._build([(e.getID(), [np.asarray(lane.getShape(), dtype=float) for lane in e.getLanes()
                                  if is_car_lane(lane)]) for e in car_edges(net, internal=False)],
                    max_heading_error_rad, max_distance_m)

    @classmethod
    def from_shapes(cls, edges: list[tuple[str, list[np.ndarray]]], max_heading_error_rad: float = 1.0,
                    max_distance_m: float = 8.0) -> "LaneMatcher":
        """From (edge id, its car lanes' centre lines) in the net's order, e.g. the cached LaneNetwork's."""
        matcher = cls.__new__(cls)
        matcher._build(edges, max_heading_error_rad, max_distance_m)
        return matcher

    def _build(self, edges: list[tuple[str, list[np.ndarray]]], max_heading_error_rad: float,
               max_distance_m: float) -> None:
        starts, ends, owner = [], [], []
        self.edge_ids: list[str] = []
        for edge_id, shapes in edges:
            k = len(self.edge_ids)
            self.edge_ids.append(edge_id)
            for shp in shapes:
                shp = np.asarray(shp, dtype=float)[:, :2]
                if len(shp) >= 2:
                    starts.append(shp[:-1])
                    ends.append(shp[1:])
                    owner.append(np.full(len(shp) - 1, k))
        if not starts:
            raise CosimError("the SUMO net has no car lanes to match a path onto")
        self.a = np.concatenate(starts)
        self.b = np.concatenate(ends)
        self.owner = np.concatenate(owner)
        d = self.b - self.a
        self.len2 = np.maximum(np.sum(d * d, axis=1), 1e-12)
        self.heading = np.arctan2(d[:, 1], d[:, 0])
        self.cos_max = float(np.cos(max_heading_error_rad))
        self.max_distance_m = float(max_distance_m)

    def match(self, xy: np.ndarray, heading_rad: np.ndarray) -> list[str | None]:
        """Edge id per point (None where no lane of the right direction is near)."""
        out: list[str | None] = []
        d = self.b - self.a
        for (x, y), h in zip(np.asarray(xy, float), np.asarray(heading_rad, float)):
            t = np.clip(((x - self.a[:, 0]) * d[:, 0] + (y - self.a[:, 1]) * d[:, 1]) / self.len2, 0.0, 1.0)
            px = self.a[:, 0] + t * d[:, 0] - x
            py = self.a[:, 1] + t * d[:, 1] - y
            dist = np.hypot(px, py)
            ok = np.cos(self.heading - h) >= self.cos_max
            dist = np.where(ok, dist, np.inf)
            i = int(np.argmin(dist))
            out.append(self.edge_ids[self.owner[i]] if dist[i] <= self.max_distance_m else None)
        return out

    def edge_sequence(self, path_xy: np.ndarray, spacing_m: float = 2.0) -> list[str]:
        """Distinct consecutive edges a path runs along (resampled every ``spacing_m``)."""
        xy = np.asarray(path_xy, dtype=float).reshape(-1, 2)
        if len(xy) < 2:
            return [e for e in self.match(xy, np.zeros(len(xy))) if e][:1]
        # np.linalg.norm, not polyline.arc_length (np.hypot): evaluated during a run, it feeds the ego's
        # SUMO route, and the two differ in the last bit (a sample on a vertex could change its lane)
        seg = np.linalg.norm(np.diff(xy, axis=0), axis=1)
        s = np.concatenate([[0.0], np.cumsum(seg)])
        keep = np.concatenate([[True], seg > 1e-9])
        xy, s = xy[keep], s[keep]
        if len(xy) < 2:
            return [e for e in self.match(xy[:1], np.zeros(1)) if e][:1]
        samples = np.arange(0.0, s[-1] + 1e-9, spacing_m)
        px = np.interp(samples, s, xy[:, 0])
        py = np.interp(samples, s, xy[:, 1])
        idx = np.clip(np.searchsorted(s, samples, side="right") - 1, 0, len(xy) - 2)
        hd = np.arctan2(xy[idx + 1, 1] - xy[idx, 1], xy[idx + 1, 0] - xy[idx, 0])
        seq: list[str] = []
        for e in self.match(np.stack([px, py], axis=1), hd):
            if e is not None and (not seq or seq[-1] != e):
                seq.append(e)
        return seq
