"""Default mode: the polyline to smooth, from the searched route, the lead pieces and the checkpoints.

[start checkpoint, lead-in anchor, (a point along the start heading), route
nodes (intermediate checkpoints put back in), (a point along the end heading),
lead-out anchor, end checkpoint], admissible segment by segment wherever the map
allows. Route nodes closer than a blend length to an anchor or checkpoint are
left out, so the path moves sideways onto the lattice's line gently (they are
up to half a node off it).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, NamedTuple

import numpy as np

#: route nodes this close to a lead anchor or checkpoint are left out of the polyline (m)
BLEND_LENGTH_M = 3.0

SegmentOk = Callable[[np.ndarray, np.ndarray], bool]


@dataclass(frozen=True)
class PolylineInput:
    """What the polyline is made of (world m)."""

    route_xy: np.ndarray                # searched route, planner nodes
    intermediate_at: dict[int, int]     # route index of each kept intermediate checkpoint -> its row
    checkpoints_xy: np.ndarray          # all requested checkpoints
    checkpoint_admissible: np.ndarray   # per checkpoint: on an admissible cell (else not put back in)
    start_xy: np.ndarray                # the path's first point (checkpoint 0)
    end_xy: np.ndarray                  # its last point (the last checkpoint reached)
    start_anchor_xy: np.ndarray | None  # end of the lead-in (None: no lead-in)
    start_dir: np.ndarray               # unit vector of the start heading
    end_anchor_xy: np.ndarray | None    # start of the lead-out (None: no lead-out)
    end_dir: np.ndarray                 # unit vector of the end heading
    end_heading_held: bool              # the route arrives along the end heading
    spacing_m: float                    # planner node spacing

    @property
    def half_node_m(self) -> float:
        return 0.5 * self.spacing_m

    @property
    def blend_m(self) -> float:
        return max(BLEND_LENGTH_M, 2.5 * self.spacing_m)


@dataclass
class AssembledPolyline:
    """The points, the vertices the smoothed path must pass through (``fixed``), and those that set
    the tangents there (``helpers``, which simplification keeps too)."""

    points: list[np.ndarray] = field(default_factory=list)
    fixed: list[int] = field(default_factory=list)
    helpers: list[int] = field(default_factory=list)

    @property
    def xy(self) -> np.ndarray:
        return np.array(self.points)

    def add(self, p: np.ndarray, fixed: bool = False, helper: bool = False) -> None:
        self.points.append(p)
        if fixed:
            self.fixed.append(len(self.points) - 1)
        if helper:
            self.helpers.append(len(self.points) - 1)


class _LeadJoin(NamedTuple):
    """Where a lead piece meets the route: the route index, and the point along the heading (or None)."""

    route_index: int
    lead_xy: np.ndarray | None


class _Window(NamedTuple):
    """Route nodes ``first..last`` around an intermediate checkpoint, replaced by a join through it."""

    checkpoint: int
    node: int           # the route index the leg ended at
    last: int


def assemble_polyline(inp: PolylineInput, segment_ok: SegmentOk) -> AssembledPolyline:
    """The polyline to smooth; ``segment_ok(p, q)`` says whether a straight segment may be driven."""
    n = len(inp.route_xy)
    out = AssembledPolyline()
    out.add(inp.start_xy, fixed=True)
    k0 = 0
    if inp.start_anchor_xy is not None:
        out.add(inp.start_anchor_xy, fixed=True)
        join_in = _lead_in_join(inp, segment_ok)
        if join_in.lead_xy is not None:
            out.add(join_in.lead_xy, helper=True)
        k0 = join_in.route_index
    join_out = _lead_out_join(inp, k0, segment_ok)
    k1 = n - 1 if join_out is None else join_out.route_index
    windows = _checkpoint_windows(inp, k0, k1)
    _add_route(out, inp, k0, k1, windows, segment_ok)
    if join_out is not None:
        if join_out.lead_xy is not None:
            out.add(join_out.lead_xy, helper=True)
        out.add(inp.end_anchor_xy, fixed=True)
    if np.hypot(*(out.points[-1] - inp.end_xy)) > 1e-9:
        out.add(inp.end_xy)
    return out


def _lead_in_join(inp: PolylineInput, segment_ok: SegmentOk) -> _LeadJoin:
    """The first route node the lead-in reaches through a point along the start heading, else a
    near node it reaches straight."""
    route, a0, d = inp.route_xy, inp.start_anchor_xy, inp.start_dir
    n = len(route)
    lead_pt = a0 + inp.half_node_m * d
    for reach in (inp.blend_m, 1.5 * inp.half_node_m):
        ks = [k for k in range(1, n) if np.dot(route[k] - a0, d) >= reach]
        k = next((k for k in ks[:4] if segment_ok(a0, lead_pt) and segment_ok(lead_pt, route[k])), None)
        if k is not None:
            return _LeadJoin(k, lead_pt)
    return _LeadJoin(next((k for k in range(min(n - 1, 6), -1, -1) if segment_ok(a0, route[k])), 0), None)


def _lead_out_join(inp: PolylineInput, k0: int, segment_ok: SegmentOk) -> _LeadJoin | None:
    """The last route node (from ``k0``) joined to the lead-out anchor, through a point along the end
    heading when the route arrives along it; None when the anchor is left out."""
    route, b0, d = inp.route_xy, inp.end_anchor_xy, inp.end_dir
    n = len(route)
    if b0 is None:
        return None
    if not inp.end_heading_held:
        return _LeadJoin(n - 1, None) if segment_ok(route[-1], b0) else None
    lead_pt = b0 - inp.half_node_m * d
    for reach in (inp.blend_m, 1.5 * inp.half_node_m):
        ks = [k for k in range(n - 2, k0 - 1, -1) if np.dot(b0 - route[k], d) >= reach]
        k = next((k for k in ks[:4] if segment_ok(route[k], lead_pt) and segment_ok(lead_pt, b0)), None)
        if k is not None:
            return _LeadJoin(k, lead_pt)
    return _LeadJoin(next((k for k in range(max(k0, n - 7), n) if segment_ok(route[k], b0)), n - 1), None)


def _checkpoint_windows(inp: PolylineInput, k0: int, k1: int) -> dict[int, _Window]:
    """Per intermediate checkpoint between route indices ``k0`` and ``k1``: the route nodes within the
    blend length around it, keyed by the first of them."""
    route, cps = inp.route_xy, inp.checkpoints_xy
    blend = inp.blend_m
    windows: dict[int, _Window] = {}
    taken = -1
    for k in sorted(inp.intermediate_at):
        j = inp.intermediate_at[k]
        if not (inp.checkpoint_admissible[j] and k0 < k < k1):
            continue
        lo = hi = k
        while lo - 1 > max(k0, taken) and np.hypot(*(route[lo - 1] - cps[j])) < blend:
            lo -= 1
        while hi + 1 < k1 and np.hypot(*(route[hi + 1] - cps[j])) < blend:
            hi += 1
        windows[lo] = _Window(j, k, hi)
        taken = hi
    return windows


def _add_route(out: AssembledPolyline, inp: PolylineInput, k0: int, k1: int, windows: dict[int, _Window],
               segment_ok: SegmentOk) -> None:
    """Route nodes ``k0..k1``, each checkpoint window replaced by a join through its checkpoint."""
    route = inp.route_xy
    k = k0
    while k <= k1:
        w = windows.get(k)
        if w is None:
            out.add(route[k])
            k += 1
            continue
        if not _add_smooth_join(out, inp, w, segment_ok):
            # no smooth way through the checkpoint: the lattice's nodes, the checkpoint in place of its node
            cp = inp.checkpoints_xy[w.checkpoint]
            for kk in range(k, w.last + 1):
                if kk == w.node and segment_ok(out.points[-1], cp) and segment_ok(cp, route[kk + 1]):
                    out.add(cp, fixed=True)
                else:
                    out.add(route[kk])
        k = w.last + 1


def _add_smooth_join(out: AssembledPolyline, inp: PolylineInput, w: _Window, segment_ok: SegmentOk) -> bool:
    """Through the checkpoint along the line from the previous point to the node after the window,
    half a node either side; False (nothing added) when a segment of it is not admissible."""
    cp = inp.checkpoints_xy[w.checkpoint]
    half = inp.half_node_m
    prev_p, nxt = out.points[-1], inp.route_xy[w.last + 1]
    tan = nxt - prev_p
    tan = tan / (np.hypot(*tan) or 1.0)
    before, after = cp - half * tan, cp + half * tan
    if not (segment_ok(prev_p, before) and segment_ok(before, cp) and segment_ok(cp, after)
            and segment_ok(after, nxt)):
        return False
    out.add(before, helper=True)
    out.add(cp, fixed=True)
    out.add(after, helper=True)
    return True
