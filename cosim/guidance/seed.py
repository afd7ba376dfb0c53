"""Seed compatibility mode: the seed planner's exact rules (spec G3, G6-G10), in seed pixels.

Everything here works in the seed's pixel frame: ``[col, row]``, 1-based, rows
growing down, headings as map orientations (degrees CCW on screen). The
conversion to and from our world frame happens in :mod:`cosim.guidance.seed_mode`
only. On the two seed maps this reproduces ``run_points.mat`` and
``sampled_path_0.05_meters.mat`` exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cosim.guidance.core import LOSS_DISTANCE, LOSS_VELOCITY, SEED_MOVES, seed_backtrack, seed_search
from cosim.guidance.lattice import grid_gap_px
from cosim.world.polyline import segment_lengths

#: move names in the seed's order; index = move code
MOVE_NAMES = ("N", "NE", "E", "SE", "S", "SW", "W", "NW")
#: orientation (deg, CCW on screen) of each move
MOVE_ORIENTATION_DEG = (90, 45, 0, 315, 270, 225, 180, 135)


def orientation_to_move(orientation_deg: float) -> int:
    """Seed G7: round to the nearest 45 deg (half away from zero), return the move code."""
    q = orientation_deg / 45.0
    k = int(math.floor(abs(q) + 0.5)) * (1 if q >= 0 else -1)
    deg = (k * 45) % 360
    return MOVE_ORIENTATION_DEG.index(deg)


def road_mark_weights(occupancy: np.ndarray) -> np.ndarray:
    """Seed G5: 1.0 everywhere, 0.9 on traffic-light zones (3), 0 on stop-sign zones (4)."""
    m = np.ones(occupancy.shape)
    m[occupancy == 3] = 0.9
    m[occupancy == 4] = 0.0
    return m


def snap_point(point_px: np.ndarray, occupancy: np.ndarray, gap: int) -> tuple[int, int] | None:
    """Seed G3: the nearest of the four surrounding planner nodes on a non-zero pixel, or None."""
    px, py = int(point_px[0]), int(point_px[1])
    xs = (px - px % gap + 1, px - px % gap + 1 + gap)
    ys = (py - py % gap + 1, py - py % gap + 1 + gap)
    cands = [(xs[0], ys[0]), (xs[1], ys[0]), (xs[0], ys[1]), (xs[1], ys[1])]
    d = [math.hypot(cx - point_px[0], cy - point_px[1]) for cx, cy in cands]
    order = sorted(range(4), key=lambda i: d[i])  # stable: ties keep UL, UR, LL, LR
    h, w = occupancy.shape
    for i in order:
        cx, cy = cands[i]
        if 1 <= cx <= w and 1 <= cy <= h and occupancy[cy - 1, cx - 1] != 0:
            return cx, cy
    return None


@dataclass
class SeedRoute:
    """Result of the seed search: rows ``[gx, gy, cost, v, distance, omega]`` (grid coords 1-based)."""

    rows: np.ndarray
    run_points_px: np.ndarray          # (m, 2) [col, row] 1-based
    checkpoints_px: np.ndarray         # user points that survived (G8)
    grid_points_px: np.ndarray         # their snapped nodes
    kept_indices: list[int]
    skipped_indices: list[int]
    warnings: list[str] = field(default_factory=list)
    reached: bool = True
    failed_leg: int | None = None


def seed_plan(occupancy: np.ndarray, safe: np.ndarray, resolution_m: float, points_px: np.ndarray,
              start_orientation_deg: float, end_orientation_deg: float, loss: str = "velocity") -> SeedRoute:
    """Seed G6-G9: snap, plan every sub-path with the cell-only dynamical Dijkstra, assemble the route."""
    gap = grid_gap_px(resolution_m)
    h, w = occupancy.shape
    node_rows = np.arange(0, h, gap)
    node_cols = np.arange(0, w, gap)
    occ_nodes = occupancy[np.ix_(node_rows, node_cols)]
    safe_max = float(safe.max()) if safe.size else 0.0
    weight_px = np.ones(safe.shape) if safe_max == 0 else 1.0 - safe / safe_max
    weight = np.ascontiguousarray(weight_px[np.ix_(node_rows, node_cols)])
    drivable = weight != 1.0
    mark = np.ascontiguousarray(road_mark_weights(occupancy)[np.ix_(node_rows, node_cols)])
    free = occ_nodes != 0
    rows_n, cols_n = free.shape
    gain = 1.0 + gap * resolution_m / 10.0
    loss_code = LOSS_VELOCITY if loss == "velocity" else LOSS_DISTANCE
    start_move = orientation_to_move(start_orientation_deg)
    end_move = orientation_to_move(end_orientation_deg)

    warnings: list[str] = []
    pts = []          # (user index, user point, snapped grid coords 0-based (gr, gc))
    skipped: list[int] = []
    for i, p in enumerate(np.asarray(points_px, dtype=float)):
        sp = snap_point(p, occupancy, gap)
        if sp is None:
            skipped.append(i)
            warnings.append(f"checkpoint {i} at px {tuple(p)}: no planner node on the road nearby; dropped")
            continue
        pts.append((i, p, ((sp[1] - 1) // gap, (sp[0] - 1) // gap)))

    def px_drivable(g):
        return bool(drivable[g[0], g[1]])

    legs: list[np.ndarray] = []     # per kept sub-path: rows
    finals: list[tuple] = []        # final label of each kept sub-path
    i = 0
    failed_leg = None
    reached_all = True
    end_fixup = None
    while i < len(pts) - 1:
        a, b = pts[i][2], pts[i + 1][2]
        last = i + 1 == len(pts) - 1
        first = i == 0
        free_i = free
        target = b
        if last:
            free_i = free.copy()
            er, ec = SEED_MOVES[end_move]
            pr, pc = b
            for dr in (-1, 0, 1):
                for dc in (-1, 0, 1):
                    if (dr, dc) == (0, 0) or (dr, dc) == (-er, -ec):
                        continue
                    r, c = pr + dr, pc + dc
                    if 0 <= r < rows_n and 0 <= c < cols_n:
                        free_i[r, c] = False
            target = (pr - 2 * er, pc - 2 * ec)
        if first:
            label = (0.0, 0.0, -1, 0.0, 0.0)
        else:
            label = finals[-1]
        ok = False
        res = None
        tgt_in = 0 <= target[0] < rows_n and 0 <= target[1] < cols_n
        if px_drivable(a) and tgt_in and px_drivable(target):
            res = seed_search(free_i, drivable, weight, mark, a[0], a[1], target[0], target[1],
                              label[0], label[1], label[2], label[3], label[4],
                              first, start_move, loss_code, gain)
            ok = bool(res[0])
        if ok:
            _, cost, dist, prev, vel, om = res
            s_idx = a[0] * cols_n + a[1]
            t_idx = target[0] * cols_n + target[1]
            nodes = seed_backtrack(prev, cols_n, s_idx, t_idx)
            gr, gc = nodes // cols_n, nodes % cols_n
            leg = np.column_stack([gc + 1, gr + 1, cost[nodes], vel[nodes], dist[nodes], om[nodes]]).astype(float)
            legs.append(leg)
            finals.append((cost[t_idx], dist[t_idx], int(prev[t_idx]), vel[t_idx], om[t_idx]))
            if last:
                end_fixup = (b, end_move)
            i += 1
            continue
        if first:
            reached_all = False
            failed_leg = 0
            warnings.append(f"sub-path 0 -> 1 (checkpoint {pts[0][0]} to {pts[1][0]}) not reachable: no route")
            break
        if last:
            skipped.append(pts[i + 1][0])
            warnings.append(f"last checkpoint {pts[i + 1][0]} not reachable; the route ends at checkpoint {pts[i][0]}")
            pts.pop(i + 1)
            break
        # intermediate: drop both ends of the failing sub-path and re-plan from i-1
        skipped.extend([pts[i][0], pts[i + 1][0]])
        warnings.append(f"sub-path checkpoint {pts[i][0]} -> {pts[i + 1][0]} not reachable; both dropped")
        pts.pop(i + 1)
        pts.pop(i)
        legs.pop()
        finals.pop()
        i -= 1

    if not reached_all or len(pts) < 2:
        return SeedRoute(rows=np.zeros((0, 6)), run_points_px=np.zeros((0, 2)),
                         checkpoints_px=np.array([p[1] for p in pts]).reshape(-1, 2),
                         grid_points_px=np.zeros((0, 2)), kept_indices=[p[0] for p in pts],
                         skipped_indices=sorted(skipped), warnings=warnings, reached=False, failed_leg=failed_leg)
    g0 = pts[0][2]
    rows = [np.array([[g0[1] + 1, g0[0] + 1, 0, 0, 0, 0]], dtype=float)] + legs
    route = np.vstack(rows)
    if end_fixup is not None:
        (pr, pc), em = end_fixup
        last_row = route[-1].copy()
        last_row[0], last_row[1] = pc + 1, pr + 1
        last_row[4] += 2.0 * (math.sqrt(2.0) if em % 2 == 1 else 1.0)
        route = np.vstack([route, last_row])
    run_points = (route[:, :2] - 1) * gap + 1
    grid_pts = np.array([[p[2][1] * gap + 1, p[2][0] * gap + 1] for p in pts], dtype=float)
    return SeedRoute(rows=route, run_points_px=run_points, checkpoints_px=np.array([p[1] for p in pts]),
                     grid_points_px=grid_pts, kept_indices=[p[0] for p in pts], skipped_indices=sorted(skipped),
                     warnings=warnings, reached=True)


# ----------------------------------------------------------------------------- smoothing (G10)
def seed_knots(n_control: int) -> np.ndarray:
    """Seed G10: m+3 non-uniform knots, a normalised Gaussian cumsum (denser in the middle, not clamped)."""
    x = np.linspace(0.0, 1.0, n_control + 3)
    y = np.exp(-((x - 0.5) ** 2) / (2 * 0.5 ** 2))
    return np.cumsum(y) / np.sum(y)


def _deboor_rational(knots: np.ndarray, ctrl: np.ndarray, weights: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Rational quadratic B-spline (order 3) at parameters u, homogeneous de Boor."""
    from scipy.interpolate import BSpline

    hom = np.column_stack([ctrl * weights[:, None], weights])
    spl = BSpline(knots, hom, 2, extrapolate=True)
    val = spl(u)
    return val[:, :2] / val[:, 2:3]


def change_points(route: np.ndarray) -> np.ndarray:
    """Indices of route points where the incoming and outgoing directions differ, plus both ends."""
    d = np.diff(route, axis=0)
    ang = np.arctan2(d[:, 1], d[:, 0])
    inner = np.nonzero(ang[1:] != ang[:-1])[0] + 1
    return np.concatenate([[0], inner, [len(route) - 1]])


def seed_clusters(points: np.ndarray, aware_px: float) -> list[np.ndarray]:
    """Split change points (in order) where consecutive ones are more than ``aware_px`` apart."""
    gaps = segment_lengths(points)
    cuts = np.nonzero(gaps > aware_px)[0] + 1
    return np.split(np.arange(len(points)), cuts)


def resample_polyline_seed(poly: np.ndarray, step: float) -> np.ndarray:
    """Seed G10 step 7: the first vertex, then on each segment points ``k*step`` (k = 1, 2, ...) from
    its first vertex while the length carried over (never reset) exceeds ``step``."""
    out = [np.asarray(poly[0], dtype=float)]
    acc = 0.0
    for i in range(len(poly) - 1):
        p, q = poly[i], poly[i + 1]
        seg = q - p
        length = math.hypot(seg[0], seg[1])
        if length == 0:
            continue
        direction = seg / length
        acc += length
        k = 0
        while acc > step:
            k += 1
            out.append(p + k * step * direction)
            acc -= step
    return np.array(out).reshape(-1, 2)


def seed_smooth(run_points_px: np.ndarray, checkpoints_px: np.ndarray, resolution_m: float,
                sample_spacing_m: float = 0.05, aware_distance_m: float = 10.0) -> np.ndarray:
    """Seed G10 steps 1-7: the smoothed path in float pixels ``[col, row]``."""
    gap = grid_gap_px(resolution_m)
    route = np.asarray(run_points_px, dtype=float).copy()
    cps = np.asarray(checkpoints_px, dtype=float).copy()
    if math.hypot(*(cps[-1] - route[-1])) > gap:
        cps[-1] = route[-1]
    for j in range(1, len(cps) - 1):
        k = int(np.argmin(np.hypot(*(route - cps[j]).T)))
        route[k] = cps[j]
    cidx = change_points(route)
    cpts = route[cidx]
    aware_px = round(aware_distance_m / resolution_m)
    groups = seed_clusters(cpts, aware_px)
    bounds = [cps[0]]
    for g0, g1 in zip(groups[:-1], groups[1:]):
        bounds.append(0.5 * (cpts[g0[-1]] + cpts[g1[0]]))
    bounds.append(cps[-1])
    pieces = [cps[:1]]
    for gi, g in enumerate(groups):
        ctrl = np.vstack([bounds[gi], cpts[g], bounds[gi + 1]])
        wts = np.ones(len(ctrl))
        wts[1:-1] = 2.0
        for j, c in enumerate(ctrl):
            if np.any(np.all(cps == c, axis=1)):
                wts[j] = 3.0
        knots = seed_knots(len(ctrl))
        u = np.linspace(knots[2], knots[len(ctrl)], 100)
        pieces.append(_deboor_rational(knots, ctrl, wts, u))
    pieces.append(cps[-1:])
    poly = np.vstack(pieces)
    return resample_polyline_seed(poly, sample_spacing_m / resolution_m)


def seed_speed_profile(samples_px: np.ndarray, occupancy: np.ndarray, sample_spacing_m: float = 0.05) -> np.ndarray:
    """Seed G10 step 8: simulated velocity (1 = map maximum) per sample of the smoothed path.

    Floor 0.05; a curve when the heading change summed since the last curve
    exceeds 5 deg (v <- v cos(sum), sum reset); otherwise v <- min(1, v (1 + spacing/10));
    then times the road-mark weight of the sample's pixel.
    """
    n = len(samples_px)
    d = np.diff(samples_px, axis=0)
    th = np.arctan2(d[:, 1], d[:, 0])
    th = np.append(th, th[-1]) if n > 1 else np.zeros(n)
    dth = np.concatenate([[0.0], np.angle(np.exp(1j * np.diff(th)))])
    rc = np.clip(np.rint(samples_px[:, ::-1]).astype(int) - 1, 0, np.array(occupancy.shape) - 1)
    mark = road_mark_weights(occupancy)[rc[:, 0], rc[:, 1]]
    gain = 1.0 + sample_spacing_m / 10.0
    limit = math.radians(5.0)
    v = np.empty(n)
    vp, acc = 0.0, 0.0
    for i in range(n):
        acc += dth[i]
        if vp < 0.05:
            vi = 0.05
        elif abs(acc) > limit:
            vi = vp * math.cos(acc)
            acc = 0.0
        else:
            vi = min(1.0, vp * gain)
        vi *= mark[i]
        v[i] = vi
        vp = vi
    return v
