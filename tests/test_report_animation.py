"""The animation's pure stages: the overview's area, which log rows become frames, the panel's labels."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.report.animation import MAX_FRAMES, _AnimationRun, _frame_labels, _frames, _view_bounds_m


def test_view_is_the_route_with_a_margin():
    x_lo, x_hi, y_lo, y_hi = _view_bounds_m(np.array([0.0, 100.0]), np.array([0.0, 80.0]))
    assert (x_lo, x_hi, y_lo, y_hi) == (-15.0, 115.0, -15.0, 95.0)


def test_a_straight_route_gets_no_sliver_of_a_view():
    x_lo, x_hi, y_lo, y_hi = _view_bounds_m(np.array([0.0, 200.0]), np.array([5.0, 5.0]))
    assert (x_lo, x_hi) == (-15.0, 215.0)
    assert (y_hi - y_lo) == pytest.approx(0.6 * 230.0) and (y_lo + y_hi) / 2 == pytest.approx(5.0)
    x_lo, x_hi, y_lo, y_hi = _view_bounds_m(np.array([3.0, 3.0]), np.array([0.0, 200.0]))
    assert (x_hi - x_lo) == pytest.approx(0.6 * 230.0) and (y_lo, y_hi) == (-15.0, 215.0)


def _run(n: int, traffic=None) -> _AnimationRun:
    t = np.arange(n, dtype=float)
    log = {"tick": np.arange(n), "x_m": t, "y_m": 2 * t, "theta_rad": 0.1 * t}
    return _AnimationRun(scenario=None, grid=None, log=log, paths=[], traffic=traffic or {}, map_rgb=None)


def test_frames_take_every_stride_th_row_and_mark_the_last():
    frames = list(_frames(_run(10)))
    assert [f.row for f in frames] == list(range(10)) and [f.last for f in frames] == [False] * 9 + [True]
    n = 2 * MAX_FRAMES + 1
    frames = list(_frames(_run(n)))
    assert len(frames) <= MAX_FRAMES and [f.row for f in frames[:3]] == [0, 3, 6]
    assert frames[-1].last and not any(f.last for f in frames[:-1])
    f = frames[1]
    assert (f.x_m, f.y_m, f.theta_rad) == (3.0, 6.0, pytest.approx(0.3))


def test_frames_carry_the_traffic_of_their_tick():
    person = np.array([[1.0, 2.0]])
    box = np.zeros((1, 4, 2))
    frames = list(_frames(_run(3, {1: (box, person)})))
    assert frames[0].others.shape == (0, 4, 2) and frames[0].persons.shape == (0, 2)
    assert frames[1].others is box and frames[1].persons is person


def test_labels_name_the_flags_then_the_reason_gps_and_event():
    log = {"red_light": np.array([0, 1]), "gps_lost": np.array([0, 1]), "reason": np.array(["cruise", "red_light"]),
           "gps_fix": np.array([1, 0]), "event": np.array(["", "kidnap"], dtype=object)}
    assert _frame_labels(log, 0) == ["control: cruise"]
    assert _frame_labels(log, 1) == ["red light", "gps lost", "control: red_light", "no GPS fix", "EVENT: kidnap"]
