"""Default path smoothing: clamped cubic B-splines per cluster, checked against the map.

The route polyline (checkpoints put back in) is cut into clusters of change
points by the aware distance, as in the seed, but each cluster gets a
*clamped* cubic B-spline (scipy) that starts and ends on its boundaries with
the tangent of the straight piece there, so the joined path is tangent
continuous. Every cluster's curve is checked against the admissible cells; one
that leaves them is refitted with a tighter control polygon (points added on
its legs near the corners) and, as the last resort, replaced by its polyline,
which the search already checked. The whole path is resampled by arc length at
a fixed spacing, with heading and curvature per sample.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.interpolate import BSpline

from cosim.guidance.lattice import cells_admissible

#: leg shortening used by the successive refits of a cluster that leaves the admissible cells (m)
TIGHTEN_STEPS_M = (None, 3.0, 1.5, 0.75, 0.35, 0.15)
#: dense evaluation step of the splines before resampling (m)
DENSE_STEP_M = 0.01


def change_point_indices(poly: np.ndarray, angle_tol_rad: float = 1e-6) -> np.ndarray:
    """Vertices where the direction changes (beyond a tolerance), plus both ends."""
    d = np.diff(poly, axis=0)
    ang = np.arctan2(d[:, 1], d[:, 0])
    turn = np.abs(np.angle(np.exp(1j * (ang[1:] - ang[:-1]))))
    inner = np.nonzero(turn > angle_tol_rad)[0] + 1
    return np.concatenate([[0], inner, [len(poly) - 1]])


def _clamped_spline_points(ctrl: np.ndarray, step_m: float) -> np.ndarray:
    """Clamped B-spline (cubic, or lower when there are few points) through the first and last control points."""
    m = len(ctrl)
    if m <= 2:
        return _dense_line(ctrl, step_m)
    k = min(3, m - 1)
    # chord-length-averaged interior knots keep the parameter speed even on long and short legs
    legs = np.hypot(*np.diff(ctrl, axis=0).T)
    u = np.concatenate([[0.0], np.cumsum(legs)])
    u /= u[-1]
    inner = [np.mean(u[j:j + k]) for j in range(1, m - k)]
    knots = np.concatenate([np.zeros(k + 1), inner, np.ones(k + 1)])
    spl = BSpline(knots, ctrl, k)
    n = max(8, int(math.ceil(legs.sum() / step_m)) + 1)
    return spl(np.linspace(0.0, 1.0, n))


def _dense_line(poly: np.ndarray, step_m: float) -> np.ndarray:
    out = [poly[:1]]
    for a, b in zip(poly[:-1], poly[1:]):
        n = max(1, int(math.ceil(math.hypot(*(b - a)) / step_m)))
        t = np.linspace(0.0, 1.0, n + 1)[1:, None]
        out.append(a + (b - a) * t)
    return np.vstack(out)


def _tighten(ctrl: np.ndarray, leg_m: float) -> np.ndarray:
    """Add points on every leg ``leg_m`` from its ends, so the curve hugs the corners."""
    out = [ctrl[0]]
    for a, b in zip(ctrl[:-1], ctrl[1:]):
        d = b - a
        length = math.hypot(*d)
        if length > 2.5 * leg_m:
            out.append(a + d * (leg_m / length))
            out.append(b - d * (leg_m / length))
        out.append(b)
    return np.array(out)


def smooth_polyline(poly_xy: np.ndarray, admissible_of, aware_distance_m: float,
                    fixed_indices: tuple[int, ...] = ()) -> tuple[np.ndarray, int]:
    """Dense smoothed curve through ``poly_xy`` (world m); returns (points, clusters refitted).

    ``admissible_of(xy) -> bool array`` says which points may be driven.
    ``fixed_indices`` are vertices the curve must pass through (cluster
    boundaries with the straight piece's tangent); the polyline ends always are.
    """
    poly = np.asarray(poly_xy, dtype=float)
    keep = np.concatenate([[True], np.hypot(*np.diff(poly, axis=0).T) > 1e-9])
    remap = np.cumsum(keep) - 1
    poly = poly[keep]
    fixed = sorted({0, len(poly) - 1, *[int(remap[i]) for i in fixed_indices]})
    out = [poly[:1]]
    refits = 0
    for a, b in zip(fixed[:-1], fixed[1:]):
        piece = poly[a:b + 1]
        dense, n = _smooth_piece(piece, admissible_of, aware_distance_m)
        refits += n
        out.append(dense[1:])
    return np.vstack(out), refits


def _smooth_piece(piece: np.ndarray, admissible_of, aware_distance_m: float) -> tuple[np.ndarray, int]:
    cidx = change_point_indices(piece)
    cpts = piece[cidx]
    gaps = np.hypot(*np.diff(cpts, axis=0).T)
    cuts = np.nonzero(gaps > aware_distance_m)[0] + 1
    groups = np.split(np.arange(len(cpts)), cuts)
    bounds = [cpts[0]]
    for g0, g1 in zip(groups[:-1], groups[1:]):
        bounds.append(0.5 * (cpts[g0[-1]] + cpts[g1[0]]))
    bounds.append(cpts[-1])
    out = [piece[:1]]
    refits = 0
    for gi, g in enumerate(groups):
        ctrl = [bounds[gi]] + [p for p in cpts[g] if np.hypot(*(p - bounds[gi])) > 1e-9
                               and np.hypot(*(p - bounds[gi + 1])) > 1e-9] + [bounds[gi + 1]]
        ctrl = np.array(ctrl)
        dense = None
        for step in TIGHTEN_STEPS_M:
            c = ctrl if step is None else _tighten(ctrl, step)
            cand = _clamped_spline_points(c, DENSE_STEP_M)
            if admissible_of(cand).all():
                dense = cand
                break
            refits += 1
        if dense is None:
            dense = _dense_line(ctrl, DENSE_STEP_M)
        out.append(dense[1:])
    return np.vstack(out), refits


def resample(dense_xy: np.ndarray, spacing_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Points every ``spacing_m`` of arc length along a dense polyline, the last point kept exactly."""
    seg = np.hypot(*np.diff(dense_xy, axis=0).T)
    keep = np.concatenate([[True], seg > 0])
    dense_xy = dense_xy[keep]
    s = np.concatenate([[0.0], np.cumsum(seg[seg > 0])])
    total = s[-1]
    n = int(math.floor(total / spacing_m + 1e-9))
    targets = np.arange(n + 1) * spacing_m
    if total - targets[-1] > 1e-3 * spacing_m:
        targets = np.append(targets, total)
    else:  # the end lands on the spacing (to rounding): it is the last sample
        targets[-1] = total
    x = np.interp(targets, s, dense_xy[:, 0])
    y = np.interp(targets, s, dense_xy[:, 1])
    return np.column_stack([x, y]), targets


def heading_and_curvature(xy: np.ndarray, s_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tangent heading (rad, wrapped) and signed curvature (1/m, left positive) per sample."""
    if len(xy) < 2:
        return np.zeros(len(xy)), np.zeros(len(xy))
    d = np.diff(xy, axis=0)
    seg_heading = np.arctan2(d[:, 1], d[:, 0])
    # vertex heading: the mean direction of the two adjacent segments (ends: their segment)
    un = np.unwrap(seg_heading)
    heading = np.empty(len(xy))
    heading[0] = un[0]
    heading[-1] = un[-1]
    heading[1:-1] = 0.5 * (un[:-1] + un[1:])
    curvature = np.gradient(heading, s_m) if len(xy) > 2 else np.zeros(len(xy))
    heading = np.angle(np.exp(1j * heading))
    heading = np.where(heading == -math.pi, math.pi, heading)
    return heading, curvature


def points_admissible(admissible: np.ndarray, world_to_cell_float, xy: np.ndarray) -> np.ndarray:
    """Admissibility of world points on the pixel grid."""
    return cells_admissible(admissible, world_to_cell_float(xy))
