"""cosim.world.polyline: the one home of polyline geometry (pure functions, world metres)."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.world.polyline import (arc_length, point_at_arc_length, point_at_fraction, polyline_length,
                                  polyline_outline, polyline_tail, project_point, segment_lengths,
                                  straightest_point_near)

L_SHAPE = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 4.0]])


def test_lengths_and_arc_length():
    assert segment_lengths(L_SHAPE) == pytest.approx([3.0, 4.0])
    assert arc_length(L_SHAPE) == pytest.approx([0.0, 3.0, 7.0])
    assert polyline_length(L_SHAPE) == 7.0
    assert len(arc_length(np.zeros((0, 2)))) == 0 and polyline_length(np.zeros((1, 2))) == 0.0


def test_arc_length_is_bit_identical_to_the_hypot_cumsum_it_replaces():
    xy = np.cumsum(np.random.default_rng(3).normal(size=(200, 2)), axis=0)
    expected = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    assert np.array_equal(arc_length(xy), expected)


def test_points_along():
    assert point_at_arc_length(L_SHAPE, 5.0) == pytest.approx([3.0, 2.0])
    assert point_at_arc_length(L_SHAPE, 99.0) == pytest.approx([3.0, 4.0])   # clamped
    assert point_at_fraction(L_SHAPE, 0.5) == pytest.approx([3.0, 0.5])
    assert point_at_fraction(L_SHAPE, 0.0) == pytest.approx([0.0, 0.0])


def test_projection():
    dist, s, i, foot = project_point(L_SHAPE, np.array([4.0, 1.0]))
    assert (dist, s, i) == pytest.approx((1.0, 4.0, 1)) and foot == pytest.approx([3.0, 1.0])


def test_tail():
    tail = polyline_tail(L_SHAPE, 5.0)
    assert np.allclose(tail, [[2.0, 0.0], [3.0, 0.0], [3.0, 4.0]])
    assert polyline_length(tail) == pytest.approx(5.0)
    assert np.array_equal(polyline_tail(L_SHAPE, 10.0), L_SHAPE)   # shorter than asked: all of it


def test_outline_of_a_straight_line_is_its_rectangle():
    out = polyline_outline(np.array([[0.0, 0.0], [10.0, 0.0]]), 2.0)
    assert np.allclose(out, [[0.0, 1.0], [10.0, 1.0], [10.0, -1.0], [0.0, -1.0]])
    corner = polyline_outline(L_SHAPE, 2.0)
    assert corner.shape == (6, 2) and corner[1] == pytest.approx([2.0, 1.0])   # mitred inner corner
    with pytest.raises(ValueError):
        polyline_outline(np.zeros((1, 2)), 1.0)


def test_straightest_point_avoids_the_bend():
    # 0..40 m east, a bend, then 40 m north: aiming at the bend gives a point on a straight part
    xy = np.concatenate([np.stack([np.arange(0.0, 41.0), np.zeros(41)], axis=1),
                         np.stack([np.full(40, 40.0), np.arange(1.0, 41.0)], axis=1)])
    p = straightest_point_near(xy, 40.0)
    s = project_point(xy, p)[1]
    assert abs(s - 40.0) > 8.0 - 1e-9 and abs(s - 40.0) <= 0.25 * 80.0 + 1e-9
    # on a straight line it is the point asked for
    line = np.stack([np.arange(0.0, 101.0), np.zeros(101)], axis=1)
    assert straightest_point_near(line, 30.0) == pytest.approx([30.0, 0.0])
