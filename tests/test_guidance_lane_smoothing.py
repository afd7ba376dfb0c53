"""Lanes mode's smoothing and corridor: a junction's internal lane (a curve of short legs between long
straight ones) is smoothed within the car's turning radius, and the corridor's erosion is the exact
distance transform's admissible layer to the bit."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.guidance.lanes_mode import EVEN_LEGS_M
from cosim.guidance.safety import _forbidden_disk, admissible_by_erosion, safety_layers
from cosim.guidance.smoothing import heading_and_curvature, resample, smooth_polyline

#: a right turn through a junction on the Montgomery College campus (route 1 of benchmarks/plan_lanes.py):
#: the smoothing cluster of internal lane :2418257023_3_0 between its two edges, world metres less an offset
TURN_XY = np.array([[960.66, 431.30], [970.64, 436.91], [972.89, 437.92], [974.74, 438.18], [976.21, 437.71],
                    [977.28, 436.50], [1020.22, 359.46]]) - [950.0, 330.0]
#: the car's minimum turning radius (L / tan(max steer) of the default car)
RADIUS_M = 2.2


def _within_of(poly: np.ndarray, half_width_m: float):
    """Points within ``half_width_m`` of a polyline (a lane corridor without a map)."""
    a, b = poly[:-1], poly[1:]

    def check(xy: np.ndarray) -> np.ndarray:
        d = b - a
        t = np.clip(np.einsum("pkj,kj->pk", xy[:, None, :] - a[None], d) / np.sum(d * d, axis=1), 0.0, 1.0)
        near = a[None] + t[..., None] * d[None]
        return np.min(np.hypot(*(xy[:, None, :] - near).transpose(2, 0, 1)), axis=1) <= half_width_m
    return check


def _max_curvature(dense: np.ndarray) -> float:
    xy, s_m = resample(dense, 0.05)
    return float(np.abs(heading_and_curvature(xy, s_m)[1]).max())


def test_a_junction_turn_of_short_legs_between_long_ones_is_smoothed_within_the_car_radius():
    """The ladder's fits of the polygon as it is bend sharply where the short legs meet the long one, and
    its merged corners leave the lane: no fit within 2.2 m. With even legs the spline follows the lane."""
    checks = [_within_of(TURN_XY, 0.35)]   # the lane's corridor
    old, _, curved = smooth_polyline(TURN_XY, checks, 4.0, (), 1.0 / RADIUS_M, dense_step_m=0.05, trial_step_m=0.2)
    assert curved == 1 and _max_curvature(old) > 1.0 / RADIUS_M + 0.03
    new, _, curved = smooth_polyline(TURN_XY, checks, 4.0, (), 1.0 / RADIUS_M, dense_step_m=0.05,
                                     trial_step_m=0.2, least_curved=True, even_legs_m=EVEN_LEGS_M)
    assert curved == 0 and _max_curvature(new) <= 1.0 / RADIUS_M
    assert checks[0](new).all()
    assert np.allclose(new[0], TURN_XY[0]) and np.allclose(new[-1], TURN_XY[-1])


def test_with_no_fit_within_the_bound_the_least_curved_admissible_fit_of_any_corridor_is_kept():
    """No fit meets the bound: grid mode keeps the first corridor's first (loosest) admissible fit, lanes
    mode (``least_curved``) the least curved admissible fit of all corridors."""
    def anywhere(xy):
        return np.ones(len(xy), bool)
    checks = [_within_of(TURN_XY, 0.35), anywhere]
    bound = 0.05   # the turn cannot be driven this wide: every fit is too curved
    first, _, c1 = smooth_polyline(TURN_XY, checks, 4.0, (), bound, dense_step_m=0.05, trial_step_m=0.2)
    least, _, c2 = smooth_polyline(TURN_XY, checks, 4.0, (), bound, dense_step_m=0.05, trial_step_m=0.2,
                                   least_curved=True)
    assert c1 == c2 == 1
    assert checks[0](first).all() and not checks[0](least).all()   # the least curved one is in the wide one
    assert _max_curvature(least) < 0.5 * _max_curvature(first)


@pytest.mark.parametrize("seed", range(4))
def test_the_corridor_erosion_is_the_exact_distance_transform_admissible_layer(seed):
    rng = np.random.default_rng(seed)
    for _ in range(200):
        h, w = (int(v) for v in rng.integers(1, 120, 2))
        codes = (rng.random((h, w)) > rng.uniform(0.0, 0.3)).astype(np.uint8) * rng.integers(1, 5)
        res = float(rng.choice([0.05, 0.1, 0.2, 0.25]))
        for forbidden in (float(rng.uniform(0.0, 1.5)), 0.954):
            exact = safety_layers(codes, res, 0.0, forbidden).admissible
            assert np.array_equal(admissible_by_erosion(codes, res, forbidden), exact), (h, w, res, forbidden)
    # a forbidden distance on a cell distance (k cells, k cells diagonally) is left to the transform: there its
    # float32 rounding decides, and that is not the same from one call to the next
    for k in range(1, 8):
        for forbidden in (k * 0.2, float(np.sqrt(2.0) * k * 0.2), float(np.sqrt(5.0) * k * 0.2)):
            assert _forbidden_disk(0.2, forbidden) is None
    assert _forbidden_disk(0.2, 0.954) is not None


def test_the_spline_curvature_bound_is_never_below_a_sampled_curvature():
    """A fit whose bound is within the car's limit skips evaluating its curvature: the bound must hold."""
    from cosim.guidance.smoothing import _ClampedSpline, _SplineSamples

    rng = np.random.default_rng(7)
    finite = 0
    for _ in range(400):
        m = int(rng.integers(3, 12))
        ctrl = np.cumsum(rng.normal(size=(m, 2)) * rng.uniform(0.2, 10.0), axis=0) + rng.uniform(-2000, 2000, 2)
        spline = _ClampedSpline(ctrl)
        bound = spline.curvature_bound()
        assert _SplineSamples(spline, 0.002).max_curvature <= bound, ctrl
        finite += bool(np.isfinite(bound))
    # the junction turn: its bound is finite and within a factor of the samples' curvature
    spline = _ClampedSpline(TURN_XY[1:6])
    sampled = _SplineSamples(spline, 0.002).max_curvature
    assert sampled <= spline.curvature_bound() < 20 * sampled
    assert finite > 30   # random walks: many turn back, where no bound is finite


@pytest.mark.parametrize("shape", [(300, 257), (256, 384)])
def test_the_corridor_tiles_read_back_what_was_written_and_nothing_off_the_grid(shape):
    from cosim.guidance.lane_corridor import TILE, _TileWriter

    rng = np.random.default_rng(3)
    h, w = shape
    full = np.zeros(shape, np.uint8)
    writer = _TileWriter(shape)
    for _ in range(12):
        r0, c0 = int(rng.integers(0, h - 40)), int(rng.integers(0, w - 40))
        r1, c1 = min(h, r0 + int(rng.integers(1, 150))), min(w, c0 + int(rng.integers(1, 150)))
        bits = rng.integers(0, 16, (r1 - r0, c1 - c0)).astype(np.uint8)
        full[r0:r1, c0:c1] |= bits
        writer.or_window(r0, c0, bits)
    layers = writer.done()
    rows = rng.integers(-3 * TILE, h + 3 * TILE, 20000)
    cols = rng.integers(-3 * TILE, w + 3 * TILE, 20000)
    on = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
    for bit in range(4):
        want = np.zeros(len(rows), bool)
        want[on] = (full[rows[on], cols[on]] >> bit) & 1 == 1
        assert np.array_equal(layers.at(rows, cols, bit), want)
        inside = np.nonzero(on)[0][:500]
        assert np.array_equal(layers.at(rows[inside], cols[inside], bit), want[inside])   # no clipping needed
