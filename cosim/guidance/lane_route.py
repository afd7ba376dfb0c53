"""Lanes mode, the route: checkpoints snapped to car lanes, SUMO's route between them, the lanes taken.

Pure: a :class:`cosim.world.lane_network.LaneNetwork` (arrays) in, a
:class:`LaneRoute` (a polyline along lane centre lines and, through
junctions, the internal lanes of the connections taken) out. The router is
sumolib's (:func:`cosim.world.lane_network.route_edges`).

- Snapping: a checkpoint with a heading goes to the nearest car lane whose
  direction is within :data:`SNAP_HEADING_TOLERANCE_RAD` of it; one without
  (intermediate checkpoints) to the nearest car lane, taking its heading.
  Farther than :data:`SNAP_MAX_DISTANCE_M` from every such lane is an error
  naming the checkpoint, the distance and the nearest lane.
- Turnarounds: a connection of direction ``t`` is used only when the lanes it
  joins lie at least the car's turning diameter apart; else the route goes
  around the block.
- Lanes: on each edge the lane that has a connection to the next edge of the
  route (and, where it can, one whose connection reaches a lane of the next
  edge that needs no change there); a change of lane is a smooth blend of
  :data:`LANE_CHANGE_M` between the two centre lines, where the net has the
  lanes side by side.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cosim.world.lane_network import LaneNetwork, route_edges, routing_net
from cosim.world.polyline import arc_length, segment_lengths

#: a checkpoint farther than this from the centre line of every fitting car lane is an error (m)
SNAP_MAX_DISTANCE_M = 5.0
#: a headed checkpoint fits lanes whose direction is within this of its heading
SNAP_HEADING_TOLERANCE_RAD = math.radians(60.0)
#: length of a planned lane change (m), shorter where the edge is
LANE_CHANGE_M = 12.0
#: a lane change to pass a standing car is as short as the car's radius allows, by this factor: a smoothstep
#: blend of length L across lanes d apart curves at most 6 d / L^2, so L = factor * sqrt(6 d R)
PASS_CHANGE_FACTOR = 1.0
#: point spacing along a lane change (m)
LANE_CHANGE_STEP_M = 0.5


class LaneRouteError(ValueError):
    """No lane route: a checkpoint far from every car lane, or no route between two of them."""

    def __init__(self, message: str, checkpoint: int | None = None):
        super().__init__(message)
        #: the checkpoint the error is about (None: the route as a whole)
        self.checkpoint = checkpoint


@dataclass(frozen=True)
class LaneSnap:
    """A checkpoint on a car lane: lane row, arc length along its centre line, the foot point and the lane's heading."""

    lane: int
    s_m: float
    distance_m: float
    xy: np.ndarray
    heading_rad: float


@dataclass(frozen=True)
class LaneRoute:
    """The route's polyline along lane centre lines, the lane row of each of its points, the edges taken."""

    xy: np.ndarray                  # (N, 2) world m
    lane_of_point: np.ndarray       # (N,) int, lane row of each point (internal lanes too)
    edges: list[str]                # edge ids in driving order (checkpoints' edges repeated once)
    lanes: list[str]                # lane ids in driving order, internal lanes included
    snaps: list[LaneSnap]           # per kept checkpoint
    kept: list[int]                 # rows of the request's checkpoints the route passes
    skipped: list[int]
    lane_changes: int
    warnings: list[str]


def _segments_of(first_point: np.ndarray, n_seg: np.ndarray, lane: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(index of each segment's first point, its lane) for lanes of ``n_seg`` segments from ``first_point``."""
    total = int(n_seg.sum())
    lane_start = np.repeat(np.cumsum(n_seg) - n_seg, n_seg)
    return np.repeat(first_point, n_seg) + (np.arange(total) - lane_start), np.repeat(lane, n_seg)


def _running_start(seg_len: np.ndarray, n_seg: np.ndarray) -> np.ndarray:
    """Per lane, the arc length at each segment's start (0, a, a + b, ...): lane by lane ``np.cumsum``'s
    sums, added in the same order, so the same numbers bit for bit."""
    out = np.zeros(len(seg_len))
    lane_start = np.cumsum(n_seg) - n_seg
    for j in range(1, int(n_seg.max(initial=0))):
        at = lane_start[n_seg > j] + j
        out[at] = out[at - 1] + seg_len[at - 1]
    return out


def _lane_sums(seg_all: np.ndarray, first_point: np.ndarray, n_seg: np.ndarray) -> np.ndarray:
    """Per lane, the sum of its ``n_seg`` segment lengths from ``first_point`` (0 for none), bit for bit as
    each lane's own ``ndarray.sum``: numpy adds fewer than :data:`_SEQUENTIAL_SUM_BELOW` numbers one after
    the other from 0 (done here for all lanes at once), more pairwise (those lanes are summed one by one)."""
    out = np.zeros(len(n_seg))
    for j in range(min(int(n_seg.max(initial=0)), _SEQUENTIAL_SUM_BELOW)):
        short = np.nonzero((n_seg > j) & (n_seg < _SEQUENTIAL_SUM_BELOW))[0]
        out[short] += seg_all[first_point[short] + j]
    for k in np.nonzero(n_seg >= _SEQUENTIAL_SUM_BELOW)[0]:
        out[k] = float(seg_all[first_point[k]:first_point[k] + n_seg[k]].sum())
    return out


#: numpy sums shorter arrays than this one number after the other (pairwise_sum's first branch)
_SEQUENTIAL_SUM_BELOW = 8


class LaneGraph:
    """A :class:`LaneNetwork` made ready to plan on: segment arrays for snapping and sumolib's routing net.

    ``min_turn_radius_m`` decides which turnarounds the car can take (built once per network and car).
    """

    def __init__(self, lanes: LaneNetwork, min_turn_radius_m: float):
        self.lanes = lanes
        self.min_turn_radius_m = float(min_turn_radius_m)
        # segment lengths of all centre lines at once (a lane's are a slice: the same numbers as its own)
        seg_all = segment_lengths(lanes.points)
        start = lanes.lane_point_start
        n_seg = np.maximum(np.diff(start) - 1, 0)         # segments per lane
        normal = np.nonzero(~lanes.lane_internal & (n_seg > 0))[0]
        first, self.seg_lane = _segments_of(start[normal], n_seg[normal], normal)
        self.seg_a = lanes.points[first]
        self.seg_b = lanes.points[first + 1]
        self.seg_s0 = _running_start(seg_all[first], n_seg[normal])
        d = self.seg_b - self.seg_a
        self.seg_len2 = np.maximum(np.sum(d * d, axis=1), 1e-12)
        self.seg_heading = np.arctan2(d[:, 1], d[:, 0])
        self.shape_length_m = _lane_sums(seg_all, start[:-1], n_seg)
        self.connection_usable = self._usable_connections()
        self.net = routing_net(lanes, self.connection_usable)
        # connections by (from lane) for the lane choice
        usable = np.nonzero(self.connection_usable)[0]
        by_lane = usable[np.argsort(lanes.conn_from_lane[usable], kind="stable")]
        lane_of, lane_starts = np.unique(lanes.conn_from_lane[by_lane], return_index=True)
        self.conns_from: dict[int, list[int]] = dict(zip(lane_of.tolist(), (
            part.tolist() for part in np.split(by_lane, lane_starts[1:]))))

    def _usable_connections(self) -> np.ndarray:
        """Every connection but the turnarounds whose lanes lie closer than the car's turning diameter."""
        ln = self.lanes
        ok = np.ones(len(ln.conn_from_lane), bool)
        for c, d in enumerate(ln.conn_dir):
            if d != "t":
                continue
            gap = float(np.hypot(*(ln.shape(int(ln.conn_to_lane[c]))[0] - ln.shape(int(ln.conn_from_lane[c]))[-1])))
            ok[c] = gap >= 2.0 * self.min_turn_radius_m
        return ok

    # -- snapping ----------------------------------------------------------
    def nearest(self, xy: np.ndarray, heading_rad: float | None = None) -> LaneSnap | None:
        """The foot point on the nearest car lane centre line (whose direction fits ``heading_rad``, if given),
        however far; None when no lane fits."""
        x, y = float(xy[0]), float(xy[1])
        d = self.seg_b - self.seg_a
        t = np.clip(((x - self.seg_a[:, 0]) * d[:, 0] + (y - self.seg_a[:, 1]) * d[:, 1]) / self.seg_len2, 0.0, 1.0)
        fx = self.seg_a[:, 0] + t * d[:, 0]
        fy = self.seg_a[:, 1] + t * d[:, 1]
        dist = np.hypot(fx - x, fy - y)
        if heading_rad is not None:
            dist = np.where(np.cos(self.seg_heading - heading_rad) >= math.cos(SNAP_HEADING_TOLERANCE_RAD), dist, np.inf)
        i = int(np.argmin(dist))
        if not np.isfinite(dist[i]):
            return None
        s = float(self.seg_s0[i] + t[i] * math.sqrt(self.seg_len2[i]))
        return LaneSnap(lane=int(self.seg_lane[i]), s_m=s, distance_m=float(dist[i]), xy=np.array([fx[i], fy[i]]),
                        heading_rad=float(self.seg_heading[i]))

    def snap(self, index: int, xy: np.ndarray, heading_rad: float | None) -> LaneSnap:
        """Checkpoint ``index`` onto its car lane (see the module's rules); a LaneRouteError when none is near."""
        x, y = float(xy[0]), float(xy[1])
        hit = self.nearest(xy, heading_rad)
        if hit is None or hit.distance_m > SNAP_MAX_DISTANCE_M:
            near = self.nearest(xy)
            lane_id = self.lanes.lane_ids[near.lane]
            what = "car lane" if heading_rad is None else (
                f"car lane within {math.degrees(SNAP_HEADING_TOLERANCE_RAD):.0f} deg of its heading "
                f"{math.degrees(heading_rad):.0f} deg")
            far = "none on the map" if hit is None else f"the nearest is {hit.distance_m:.1f} m away"
            raise LaneRouteError(
                f"checkpoint {index} at ({x:.2f}, {y:.2f}) m is not near any {what} ({far}; the nearest car lane "
                f"is {lane_id!r}, {near.distance_m:.1f} m away, heading "
                f"{math.degrees(near.heading_rad):.0f} deg): move it within {SNAP_MAX_DISTANCE_M:.0f} m of "
                "a lane's centre line (or fix its heading) in route.checkpoints", checkpoint=index)
        return hit

    # -- routing -----------------------------------------------------------
    def _sumo_pos(self, lane: int, s_m: float) -> float:
        """A shape arc length as SUMO's lane position (lengths differ where SUMO keeps its own length)."""
        geo = self.shape_length_m[lane]
        return s_m * float(self.lanes.lane_length_m[lane]) / geo if geo > 0 else 0.0

    def leg_edges(self, a: LaneSnap, b: LaneSnap) -> list[int] | None:
        """Edge rows of SUMO's route from snap a to snap b, or None when b cannot be reached."""
        ln = self.lanes
        ea, eb = ln.edge_ids[ln.lane_edge[a.lane]], ln.edge_ids[ln.lane_edge[b.lane]]
        edges = route_edges(self.net, ea, eb, self._sumo_pos(a.lane, a.s_m), self._sumo_pos(b.lane, b.s_m))
        return None if edges is None else [ln.edge_row(e) for e in edges]

    def leg_geometry(self, edges: list[int], a: LaneSnap, b: LaneSnap,
                     blocked: frozenset[int] = frozenset()) -> tuple[list[np.ndarray], list[np.ndarray], list[int], int]:
        """Pieces of polyline, the lane rows of their points, the lanes taken, and the number of lane changes.

        ``blocked``: lane rows the start may not stay in: when the start's lane is one, the first edge
        changes at once to a neighbouring lane that reaches the next edge (a LaneRouteError when none does).
        """
        ln = self.lanes
        n = len(edges) - 1
        # exit lanes per edge: those with a connection to the next edge, refined backwards to those
        # whose connection reaches an exit lane of the next edge (no change needed there)
        exits: list[set[int]] = [set() for _ in edges]
        exits[n] = {b.lane}
        for i in range(n - 1, -1, -1):
            nxt = edges[i + 1]
            valid = {int(l) for l in ln.lanes_of_edge(edges[i])
                     if any(ln.lane_edge[ln.conn_to_lane[c]] == nxt for c in self.conns_from.get(int(l), []))}
            good = {l for l in valid if any(int(ln.conn_to_lane[c]) in exits[i + 1]
                                            for c in self.conns_from.get(l, []))}
            exits[i] = good or valid
        pieces, owners, lanes_taken = [], [], []
        changes = 0
        entry = a.lane
        passing = a.lane in blocked
        if passing:  # a neighbour of the start's lane that leads on (to the next edge, or is the goal's lane)
            exits[0] = {int(l) for l in ln.lanes_of_edge(edges[0])
                        if int(l) not in blocked and abs(int(ln.lane_index[l]) - int(ln.lane_index[a.lane])) == 1
                        and (int(l) == b.lane if n == 0 else
                             any(ln.lane_edge[ln.conn_to_lane[c]] == edges[1] for c in self.conns_from.get(int(l), [])))}
            if not exits[0]:
                raise LaneRouteError(f"no lane beside the blocked lane {ln.lane_ids[a.lane]!r} on its edge "
                                     "leads on along the route: nothing to pass by", checkpoint=0)
        for i, er in enumerate(edges):
            exit_lane = entry if entry in exits[i] else min(
                exits[i], key=lambda l: (abs(int(ln.lane_index[l]) - int(ln.lane_index[entry])), l))
            s0 = a.s_m if i == 0 else 0.0
            s1 = b.s_m if i == n else self.shape_length_m[exit_lane]
            if exit_lane != entry:
                changes += 1
                # passing a blocked lane: at once; on the goal's edge early, so the car arrives along the
                # goal's lane; elsewhere centred
                place = 0.0 if (i == 0 and passing) else 0.1 if (i == n and n > 0) else 0.5
                length = LANE_CHANGE_M
                if i == 0 and passing:  # the leader stands a few metres ahead: out of its lane quickly
                    apart = float(np.hypot(*(_points_at(ln.shape(entry), np.array([s0]))[0]
                                             - _points_at(ln.shape(exit_lane), np.array([s0]))[0])))
                    length = min(LANE_CHANGE_M, PASS_CHANGE_FACTOR * math.sqrt(6.0 * apart * self.min_turn_radius_m))
                xy, own = self._lane_change(entry, exit_lane, s0, s1, place, length)
                lanes_taken += [entry, exit_lane]
            else:
                xy = _lane_piece(ln.shape(entry), s0, s1)
                own = np.full(len(xy), entry)
                lanes_taken.append(entry)
            pieces.append(xy)
            owners.append(own)
            if i == n:
                break
            nxt = edges[i + 1]
            conns = [c for c in self.conns_from.get(exit_lane, []) if ln.lane_edge[ln.conn_to_lane[c]] == nxt]
            conns.sort(key=lambda c: (int(ln.conn_to_lane[c]) not in exits[i + 1], int(ln.conn_to_lane[c])))
            c = conns[0]
            for v in ln.via(c):
                pieces.append(ln.shape(int(v)))
                owners.append(np.full(len(ln.shape(int(v))), int(v)))
                lanes_taken.append(int(v))
            entry = int(ln.conn_to_lane[c])
        return pieces, owners, lanes_taken, changes

    def _lane_change(self, lane_a: int, lane_b: int, s0: float, s1: float,
                     place: float = 0.5, length_m: float = LANE_CHANGE_M) -> tuple[np.ndarray, np.ndarray]:
        """From lane a to lane b between arc lengths s0 and s1 (of lane b): a smoothstep blend of ``length_m``.

        ``place``: where the blend sits in the room left, 0 = as early as possible, 0.5 = centred.
        """
        ln = self.lanes
        span = max(s1 - s0, 1e-6)
        lc = min(length_m, 0.8 * span)
        c0 = s0 + place * (span - lc)
        s = np.unique(np.concatenate([[s0, s1], np.arange(c0, c0 + lc, LANE_CHANGE_STEP_M), [c0 + lc]]))
        fa = self.shape_length_m[lane_a] / max(self.shape_length_m[lane_b], 1e-9)
        pa = _points_at(ln.shape(lane_a), s * fa)
        pb = _points_at(ln.shape(lane_b), s)
        u = np.clip((s - c0) / max(lc, 1e-9), 0.0, 1.0)
        w = (u * u * (3.0 - 2.0 * u))[:, None]
        xy = (1.0 - w) * pa + w * pb
        return xy, np.where(w[:, 0] < 0.5, lane_a, lane_b)

    def route(self, checkpoints_xy: np.ndarray, start_heading_rad: float, end_heading_rad: float,
              blocked_lane_ids: tuple[str, ...] = ()) -> LaneRoute:
        """The lane route through the checkpoints (skipping rules as the grid planner's).

        ``blocked_lane_ids``: lanes the start may not stay in (a standing leader there): the route leaves
        the start's lane at once for a neighbour on the same edge (see :meth:`leg_geometry`).
        """
        wanted = set(blocked_lane_ids)
        blocked = frozenset(k for k, lid in enumerate(self.lanes.lane_ids) if lid in wanted) if wanted else frozenset()
        cps = np.asarray(checkpoints_xy, float)
        K = len(cps)
        snaps = [self.snap(i, cps[i], start_heading_rad if i == 0 else end_heading_rad if i == K - 1 else None)
                 for i in range(K)]
        warnings: list[str] = []
        kept, skipped = [0], []
        pieces, owners, edges_taken, lanes_taken = [], [], [], []
        changes = 0
        for j in range(1, K):
            a, b = snaps[kept[-1]], snaps[j]
            edges = self.leg_edges(a, b)
            if edges is None:
                if j < K - 1:
                    skipped.append(j)
                    warnings.append(f"checkpoint {j} (lane {self.lanes.lane_ids[b.lane]!r}) cannot be reached "
                                    f"from checkpoint {kept[-1]} on the net: skipped")
                    continue
                if len(kept) > 1:
                    skipped.append(j)
                    warnings.append(f"the goal (lane {self.lanes.lane_ids[b.lane]!r}) cannot be reached from "
                                    f"checkpoint {kept[-1]} on the net: the route ends there")
                    break
                raise LaneRouteError(
                    f"checkpoint {j} at ({cps[j][0]:.2f}, {cps[j][1]:.2f}) m cannot be reached from checkpoint 0 "
                    f"on the net for a passenger car (lane {self.lanes.lane_ids[a.lane]!r} to lane "
                    f"{self.lanes.lane_ids[b.lane]!r}): check that a road joins them and that their headings "
                    "follow its lanes, or move it in route.checkpoints", checkpoint=j)
            p, o, lt, ch = self.leg_geometry(edges, a, b, blocked if len(kept) == 1 else frozenset())
            pieces += p
            owners += o
            lanes_taken += lt
            changes += ch
            edges_taken += [self.lanes.edge_ids[e] for e in (edges if not edges_taken else edges[1:])]
            kept.append(j)
        if len(kept) < 2:
            raise LaneRouteError("no checkpoint after the start can be reached on the net")
        xy = np.concatenate(pieces)
        own = np.concatenate(owners)
        # of two coinciding points (a piece's end, the next one's start) keep the later: its lane is the
        # lane of the segment that follows
        keep = np.concatenate([segment_lengths(xy) > 1e-6, [True]])
        lane_ids = []
        for k in lanes_taken:
            if not lane_ids or lane_ids[-1] != self.lanes.lane_ids[k]:
                lane_ids.append(self.lanes.lane_ids[k])
        return LaneRoute(xy=xy[keep], lane_of_point=own[keep], edges=edges_taken, lanes=lane_ids,
                         snaps=[snaps[i] for i in kept], kept=kept, skipped=skipped, lane_changes=changes,
                         warnings=warnings)


def _points_at(shape: np.ndarray, s_m: np.ndarray) -> np.ndarray:
    s = arc_length(shape)
    return np.column_stack([np.interp(s_m, s, shape[:, 0]), np.interp(s_m, s, shape[:, 1])])


def _lane_piece(shape: np.ndarray, s0: float, s1: float) -> np.ndarray:
    """The centre line between arc lengths s0 and s1 (its vertices in between kept)."""
    s = arc_length(shape)
    inner = shape[(s > s0) & (s < s1)]
    ends = np.column_stack([np.interp([s0, s1], s, shape[:, 0]), np.interp([s0, s1], s, shape[:, 1])])
    return np.vstack([ends[:1], inner, ends[1:]])
