"""Default path smoothing: clamped cubic B-splines per cluster, checked against the map and the car.

The route polyline (checkpoints put back in) is first rid of the small jogs
where the lattice meets the lead pieces and the checkpoints (Douglas-Peucker,
shortcuts checked against the map). It is then cut into clusters of change
points by the aware distance, as in the seed, but each cluster gets a
*clamped* cubic B-spline (scipy) that starts and ends on its boundaries with
the tangent of the straight piece there, so the joined path is tangent
continuous. Each cluster takes the loosest of a ladder of fits (corners
merged, legs shortened from 12 m down to 0.15 m) that stays on admissible
cells and within the car's minimum turning radius; else the loosest admissible
one (reported); as the last resort its polyline, which the search checked. The
whole path is resampled by arc length at a fixed spacing, with heading and
curvature per sample.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.interpolate import BSpline

from cosim.world.polyline import segment_lengths


#: leg lengths of the successively tighter fits of a cluster (m)
TIGHTEN_STEPS_M = (12.0, 8.0, 6.0, 4.5, 3.0, 2.0, 1.5, 0.75, 0.35, 0.15)
#: change points closer than this that turn one way are merged into one corner (m)
MERGE_DISTANCE_M = 4.0
#: dense evaluation step of the accepted splines before resampling (m)
DENSE_STEP_M = 0.01
#: evaluation step while trying candidate fits (m)
TRIAL_STEP_M = 0.05


def change_point_indices(poly: np.ndarray, angle_tol_rad: float = 1e-6) -> np.ndarray:
    """Vertices where the direction changes (beyond a tolerance), plus both ends."""
    d = np.diff(poly, axis=0)
    ang = np.arctan2(d[:, 1], d[:, 0])
    turn = np.abs(np.angle(np.exp(1j * (ang[1:] - ang[:-1]))))
    inner = np.nonzero(turn > angle_tol_rad)[0] + 1
    return np.concatenate([[0], inner, [len(poly) - 1]])


def _cross(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


class _ClampedSpline:
    """Clamped B-spline (cubic, or lower with few points) through the first and last control points.

    Made once per candidate and sampled at the trial and the dense step (:class:`_SplineSamples`).
    """

    def __init__(self, ctrl: np.ndarray):
        m = len(ctrl)
        self.ctrl = ctrl
        self.spl: BSpline | None = None
        self._bound: float | None = None
        if m <= 2:
            return
        k = min(3, m - 1)
        # chord-length-averaged interior knots keep the parameter speed even on long and short legs
        legs = segment_lengths(ctrl)
        u = np.concatenate([[0.0], np.cumsum(legs)])   # arc_length(ctrl), without measuring the legs twice
        u /= u[-1]
        # inner knot j = mean(u[j:j + k]), j = 1 .. m-k-1: the k terms summed in order, then divided (np.mean's bits)
        total = u[1:m - k].copy()
        for i in range(1, k):
            total += u[1 + i:m - k + i]
        knots = np.concatenate([np.zeros(k + 1), total / k, np.ones(k + 1)])
        self.spl = BSpline.construct_fast(knots, ctrl, k)   # valid knots by construction: skip the checks
        self.length_m = float(legs.sum())

    def curvature_bound(self) -> float:
        """An upper bound of the curvature (1/m) along the whole spline, from its control points alone.

        On each knot span the first derivative is a convex combination of k derivative control points
        and the second of k - 1: |r''| is at most their largest norm, and |r'| at least their smallest
        component along their sum; the curvature |r' x r''| / |r'|^3 is at most |r''| / |r'|^2. Inf
        where that lower bound of |r'| is not positive.
        """
        if self._bound is None:
            if self.spl is None:
                self._bound = 0.0
                return self._bound
            self._bound = _curvature_bound(self.spl.t.tolist(), self.ctrl.tolist(), self.spl.k)
        return self._bound


def _curvature_bound(t: list[float], c: list[list[float]], k: int) -> float:
    """:meth:`_ClampedSpline.curvature_bound` of knots ``t``, control points ``c``, degree ``k`` >= 2.

    Plain floats: a candidate has a few to a few dozen control points, where numpy's calls cost more.
    """
    m = len(c)
    d1 = []   # first-derivative control points
    for i in range(m - 1):
        den = t[i + k + 1] - t[i + 1]
        if not den > 0:
            return math.inf
        f = k / den
        d1.append(((c[i + 1][0] - c[i][0]) * f, (c[i + 1][1] - c[i][1]) * f))
    accel = []   # norms of the second-derivative control points
    for i in range(m - 2):
        den = t[i + k + 1] - t[i + 2]
        if not den > 0:
            return math.inf
        f = (k - 1) / den
        accel.append(math.hypot((d1[i + 1][0] - d1[i][0]) * f, (d1[i + 1][1] - d1[i][1]) * f))
    bound = 0.0
    for j in range(m - k):   # knot span j: first derivative within d1[j .. j+k-1], second within accel[j .. j+k-2]
        span = d1[j:j + k]
        ax = sum(p[0] for p in span)
        ay = sum(p[1] for p in span)
        least = min(p[0] * ax + p[1] * ay for p in span)
        if not least > 0:
            return math.inf
        # |r'| >= least / |axis| on the span, so |r''| / |r'|^2 <= max |d2| * |axis|^2 / least^2
        bound = max(bound, max(accel[j:j + k - 1]) * (ax * ax + ay * ay) / (least * least))
    return bound if math.isfinite(bound) else math.inf


class _SplineSamples:
    """A :class:`_ClampedSpline` sampled every ~``step_m``: its points and its largest curvature (1/m),
    each computed when first asked.
    """

    def __init__(self, spline: _ClampedSpline | np.ndarray, step_m: float):
        if not isinstance(spline, _ClampedSpline):
            spline = _ClampedSpline(spline)
        self._points: np.ndarray | None = None
        self._kappa: float | None = None
        if spline.spl is None:
            self._points, self._kappa = _dense_line(spline.ctrl, step_m), 0.0
            return
        self._spl = spline.spl
        n = max(8, int(math.ceil(spline.length_m / step_m)) + 1)
        self._tt = np.linspace(0.0, 1.0, n)

    @property
    def points(self) -> np.ndarray:
        if self._points is None:
            self._points = self._spl(self._tt)
        return self._points

    @property
    def max_curvature(self) -> float:
        if self._kappa is None:
            d1 = self._spl(self._tt, 1)   # derivatives evaluated in place: no derivative spline objects
            d2 = self._spl(self._tt, 2)
            speed = np.hypot(d1[:, 0], d1[:, 1])
            with np.errstate(divide="ignore", invalid="ignore"):
                kappa = np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / speed ** 3
            kappa = kappa[np.isfinite(kappa)]
            self._kappa = float(kappa.max()) if kappa.size else 0.0
        return self._kappa


def _clamped_spline_points(ctrl: np.ndarray, step_m: float) -> tuple[np.ndarray, float]:
    """Clamped B-spline through the first and last control points: points every ~``step_m``, largest curvature."""
    spline = _SplineSamples(ctrl, step_m)
    return spline.points, spline.max_curvature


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


def _merge_corners(ctrl: np.ndarray, merge_m: float) -> np.ndarray:
    """Replace runs of change points closer than ``merge_m`` that turn one way by the corner of their outer lines.

    The lattice turns in 45 deg steps one node apart; a spline through those
    close points turns on a radius of about a node. Through the single corner
    point of the lines entering and leaving the run it can turn as widely as
    its legs allow (the map check decides whether that is allowed).
    """
    n = len(ctrl)
    if n < 4:
        return ctrl
    out = [ctrl[0]]
    i = 1
    while i < n - 1:
        j = i
        while j + 2 < n and math.hypot(*(ctrl[j + 1] - ctrl[j])) < merge_m:
            turn_here = _cross(ctrl[j] - ctrl[j - 1], ctrl[j + 1] - ctrl[j])
            turn_next = _cross(ctrl[j + 1] - ctrl[j], ctrl[j + 2] - ctrl[j + 1])
            if turn_here * turn_next <= 0:
                break
            j += 1
        if j > i:
            d_in = ctrl[i] - ctrl[i - 1]
            d_out = ctrl[j + 1] - ctrl[j]
            den = _cross(d_in, d_out)
            total = abs(math.atan2(den, float(np.dot(d_in, d_out))))
            if abs(den) > 1e-12 and math.radians(5) < total < math.radians(150):
                s = _cross(ctrl[j] - ctrl[i - 1], d_out) / den
                corner = ctrl[i - 1] + s * d_in
                if s > 0 and math.hypot(*(corner - ctrl[i])) < 2 * merge_m:
                    out.append(corner)
                    i = j + 1
                    continue
        out.append(ctrl[i])
        i += 1
    out.append(ctrl[-1])
    return np.array(out)


def _subdivide(ctrl: np.ndarray, leg_m: float) -> np.ndarray:
    """The control polygon with every leg cut into equal legs of at most ``leg_m``.

    Evenly spaced control points make the spline follow a curved lane polyline with about its own
    curvature; a polygon of short legs in a curve between long straight ones bends sharply at the join.
    """
    out = [ctrl[:1]]
    for a, b in zip(ctrl[:-1], ctrl[1:]):
        n = max(1, int(math.ceil(math.hypot(*(b - a)) / leg_m)))
        out.append(a + (b - a) * (np.arange(1, n + 1) / n)[:, None])
    return np.vstack(out)


def _candidates(ctrl: np.ndarray, even_legs_m: tuple[float, ...] = ()):
    """The control polygons :func:`_fit_cluster` tries, loose to tight, each once (made as they are tried).

    Last, the polygon with even legs of each of ``even_legs_m``.
    """
    seen = {(ctrl.shape, ctrl.tobytes())}
    yield ctrl
    merged = _merge_corners(ctrl, MERGE_DISTANCE_M)   # after the first: most clusters need no other
    for leg in TIGHTEN_STEPS_M:
        for base in (merged, ctrl):
            c = _tighten(base, leg)
            key = (c.shape, c.tobytes())
            if key not in seen:
                seen.add(key)
                yield c
    for leg in even_legs_m:
        c = _subdivide(ctrl, leg)
        key = (c.shape, c.tobytes())
        if key not in seen:
            seen.add(key)
            yield c


class _Ladder:
    """A cluster's candidate fits (:func:`_candidates`), each spline evaluated once (trial and dense) for all checks.

    Made lazily, as they are tried: most clusters take the first one.
    """

    def __init__(self, ctrl: np.ndarray, dense_step_m: float, trial_step_m: float,
                 even_legs_m: tuple[float, ...] = ()):
        self._made = _candidates(ctrl, even_legs_m)
        self._ctrl: list[np.ndarray] = []
        self._spline: dict[int, _ClampedSpline] = {}
        self._trial: dict[int, _SplineSamples] = {}
        self._dense: dict[int, _SplineSamples] = {}
        self.dense_step_m, self.trial_step_m = dense_step_m, trial_step_m

    def __iter__(self):
        i = 0
        while True:
            if i == len(self._ctrl):
                c = next(self._made, None)
                if c is None:
                    return
                self._ctrl.append(c)
            yield i
            i += 1

    def spline(self, i: int) -> _ClampedSpline:
        if i not in self._spline:
            self._spline[i] = _ClampedSpline(self._ctrl[i])
        return self._spline[i]

    def within(self, i: int, max_curvature: float) -> bool:
        """Whether candidate ``i``'s curvature bound is within ``max_curvature`` (with room for the samples'
        rounding): then its samples are too, and their curvature need not be evaluated."""
        return self.spline(i).curvature_bound() * (1.0 + 1e-6) + 1e-9 <= max_curvature

    def trial(self, i: int) -> _SplineSamples:
        if i not in self._trial:
            self._trial[i] = _SplineSamples(self.spline(i), self.trial_step_m)
        return self._trial[i]

    def dense(self, i: int) -> _SplineSamples:
        if i not in self._dense:
            self._dense[i] = _SplineSamples(self.spline(i), self.dense_step_m)
        return self._dense[i]


def _fit_cluster(ctrl: np.ndarray, admissible_of, max_curvature: float, dense_step_m: float = DENSE_STEP_M,
                 trial_step_m: float = TRIAL_STEP_M, ladder: _Ladder | None = None,
                 least_curved: bool = False) -> tuple[np.ndarray, bool, float] | None:
    """The loosest fit that stays admissible and within max_curvature: (points, too curved, curvature) or None.

    The curvature is the samples' largest, or for a fit within the bound an upper bound of it
    (:meth:`_ClampedSpline.curvature_bound`).

    Candidates from loose to tight: the control polygon as it is, then at each
    leg length of :data:`TIGHTEN_STEPS_M` with its corners merged, then as it
    is. The first admissible one within the bound wins; else the first
    admissible one (flagged too curved), or with ``least_curved`` the least
    curved admissible one; None when none is admissible. ``ladder`` carries the
    evaluated splines from one check to the next.
    """
    if ladder is None:
        ladder = _Ladder(ctrl, dense_step_m, trial_step_m)
    fallback = None
    for i in ladder:
        trial = ladder.trial(i)
        # (both tests skip the candidate: the map check first, it costs less than the curvature)
        if not admissible_of(trial.points).all():
            continue
        # with a fallback in hand only a fit within the bound can win (least_curved: or a less curved one)
        if fallback is not None and trial.max_curvature > max_curvature and (
                not least_curved or trial.max_curvature >= fallback[3]):
            continue
        dense = ladder.dense(i)
        if not admissible_of(dense.points).all():
            continue
        if ladder.within(i, max_curvature):
            return dense.points, False, ladder.spline(i).curvature_bound()
        if dense.max_curvature <= max_curvature:
            return dense.points, False, dense.max_curvature
        if fallback is None or (least_curved and dense.max_curvature < fallback[2]):
            fallback = (dense.points, True, dense.max_curvature, trial.max_curvature)
    return None if fallback is None else fallback[:3]


def smooth_polyline(poly_xy: np.ndarray, admissible_of, aware_distance_m: float,
                    fixed_indices: tuple[int, ...] = (), max_curvature: float = math.inf,
                    dense_step_m: float = DENSE_STEP_M, trial_step_m: float = TRIAL_STEP_M,
                    least_curved: bool = False, even_legs_m: tuple[float, ...] = ()) -> tuple[np.ndarray, int, int]:
    """Dense smoothed curve through ``poly_xy`` (world m).

    ``admissible_of(xy) -> bool array`` says which points may be driven; a list of them is tried in
    order for each cluster, the next only where the fit within the previous is too curved.
    A cluster no check fits within ``max_curvature`` takes the first check's loosest admissible fit,
    or with ``least_curved`` the least curved admissible fit of any check. ``even_legs_m`` adds the
    candidates with even legs (:func:`_subdivide`) at the end of each cluster's ladder.
    ``fixed_indices`` are vertices the curve must pass through (cluster
    boundaries with the straight piece's tangent); the polyline ends always are.
    Returns (points, clusters not fitted by the loosest spline, clusters left
    above ``max_curvature``). The curve is evaluated every ``dense_step_m``
    (every ``trial_step_m`` while trying fits).
    """
    poly = np.asarray(poly_xy, dtype=float)
    keep = np.concatenate([[True], segment_lengths(poly) > 1e-9])
    remap = np.cumsum(keep) - 1
    poly = poly[keep]
    fixed = sorted({0, len(poly) - 1, *[int(remap[i]) for i in fixed_indices]})
    out = [poly[:1]]
    refits = too_curved = 0
    for a, b in zip(fixed[:-1], fixed[1:]):
        dense, n, c = _smooth_piece(poly[a:b + 1], admissible_of, aware_distance_m, max_curvature,
                                    dense_step_m, trial_step_m, least_curved, even_legs_m)
        refits += n
        too_curved += c
        out.append(dense[1:])
    return np.vstack(out), refits, too_curved


def _smooth_piece(piece: np.ndarray, admissible_of, aware_distance_m: float, max_curvature: float,
                  dense_step_m: float, trial_step_m: float, least_curved: bool,
                  even_legs_m: tuple[float, ...]) -> tuple[np.ndarray, int, int]:
    cidx = change_point_indices(piece)
    cpts = piece[cidx]
    gaps = segment_lengths(cpts)
    cuts = np.nonzero(gaps > aware_distance_m)[0] + 1
    groups = np.split(np.arange(len(cpts)), cuts)
    bounds = [cpts[0]]
    for g0, g1 in zip(groups[:-1], groups[1:]):
        bounds.append(0.5 * (cpts[g0[-1]] + cpts[g1[0]]))
    bounds.append(cpts[-1])
    out = [piece[:1]]
    refits = too_curved = 0
    checks = admissible_of if isinstance(admissible_of, (list, tuple)) else [admissible_of]
    for gi, g in enumerate(groups):
        inner = cpts[g]
        apart = ((np.hypot(*(inner - bounds[gi]).T) > 1e-9) & (np.hypot(*(inner - bounds[gi + 1]).T) > 1e-9))
        ctrl = np.vstack([bounds[gi], inner[apart], bounds[gi + 1]])
        fit = None
        ladder = _Ladder(ctrl, dense_step_m, trial_step_m, even_legs_m)
        for check in checks:  # a wider check only for a cluster the narrower one leaves too curved
            trial = _fit_cluster(ctrl, check, max_curvature, dense_step_m, trial_step_m, ladder, least_curved)
            if trial is not None and (fit is None or not trial[1] or (least_curved and trial[2] < fit[2])):
                fit = trial
            if fit is not None and not fit[1]:
                break
        if fit is None:
            refits += 1
            too_curved += 1
            dense = _dense_line(ctrl, dense_step_m)
        else:
            dense, curved, _ = fit
            too_curved += int(curved)
        out.append(dense[1:])
    return np.vstack(out), refits, too_curved


def simplify_polyline(poly: np.ndarray, protected: set[int], tolerance_m: float,
                      segment_ok) -> tuple[np.ndarray, dict[int, int]]:
    """Douglas-Peucker between protected vertices, keeping only shortcuts ``segment_ok`` accepts.

    Removes the small jogs where the lattice meets the lead-in, lead-out and
    checkpoints (a tenth of a metre over half a metre would be a sharp S-bend).
    Returns the simplified points and the map old index -> new index of the kept vertices.
    """
    poly = np.asarray(poly, dtype=float)
    n = len(poly)
    keep = np.zeros(n, dtype=bool)
    anchors = sorted({0, n - 1, *protected})
    keep[anchors] = True
    stack = list(zip(anchors[:-1], anchors[1:]))
    while stack:
        a, b = stack.pop()
        if b - a < 2:
            continue
        p, q = poly[a], poly[b]
        d = q - p
        length = math.hypot(*d)
        pts = poly[a + 1:b]
        if length < 1e-12:
            dev = np.hypot(*(pts - p).T)
        else:
            dev = np.abs((pts[:, 0] - p[0]) * d[1] - (pts[:, 1] - p[1]) * d[0]) / length
        k = int(np.argmax(dev))
        if dev[k] <= tolerance_m and segment_ok(p, q):
            continue
        m = a + 1 + k
        keep[m] = True
        stack += [(a, m), (m, b)]
    idx = np.nonzero(keep)[0]
    return poly[idx], {int(o): i for i, o in enumerate(idx)}


def resample(dense_xy: np.ndarray, spacing_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Points every ``spacing_m`` of arc length along a dense polyline, the last point kept exactly."""
    seg = segment_lengths(dense_xy)
    moves = seg > 0
    if not moves.all():   # (points repeated: dropped)
        dense_xy = dense_xy[np.concatenate([[True], moves])]
        seg = seg[moves]
    # the bits of arc_length(dense_xy) (the kept points), without measuring the dense path a second time
    s = np.concatenate([[0.0], np.cumsum(seg)])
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


def sample_smoothed(dense_xy: np.ndarray, spacing_m: float, too_curved: int, min_radius_m: float,
                    why_no_room: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, str | None]:
    """A smoothed path as the plan's samples: (xy, s_m, heading, curvature, warning or None).

    The warning says how many curves stayed tighter than the car's minimum turning radius
    (``why_no_room`` says why there was no room for a wider one).
    """
    xy, s_m = resample(dense_xy, spacing_m)
    heading, curvature = heading_and_curvature(xy, s_m)
    warning = None
    if too_curved:
        warning = (f"smoothing: {too_curved} curve(s) tighter than the car's minimum turning radius "
                   f"{min_radius_m:.2f} m {why_no_room}; max curvature {np.abs(curvature).max():.2f} 1/m")
    return xy, s_m, heading, curvature, warning
