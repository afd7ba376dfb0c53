"""The animation's pure stages: the overview's area, which log rows become frames, the panel's labels."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.report.animation import (MAX_FRAMES, MAX_VIDEO_S, _AnimationRun, _frame_labels, _frames, _view_bounds_m,
                                    frame_count, gauge_ticks_kmh, playback)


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
    n = 2 * MAX_FRAMES              # 80 s at 0.1 s: 1x would last 80 s, 2x lasts 40 s (within MAX_VIDEO_S)
    speed, stride = playback(n, 0.1)
    assert (speed, stride) == (pytest.approx(2.0), 2)
    frames = list(_frames(_run(n)))
    assert [f.row for f in frames[:3]] == [0, 2, 4] and len(frames) == frame_count(n, 0.1) == 401
    assert frames[-1].last and frames[-1].row == n - 1 and not any(f.last for f in frames[:-1])
    f = frames[1]
    assert (f.x_m, f.y_m, f.theta_rad) == (2.0, 4.0, pytest.approx(0.2))


@pytest.mark.parametrize("sim_s, speed", [(10.0, 1), (40.0, 1), (40.1, 2), (131.6, 4), (226.0, 8), (422.0, 16),
                                          (3000.0, 128)])
def test_playback_is_the_slowest_offered_speed_within_the_video_length(sim_s, speed):
    n = int(round(sim_s / 0.1))
    got, stride = playback(n, 0.1)
    assert got == pytest.approx(speed) and stride == speed     # at 10 fps and 0.1 s ticks: one tick per 1x
    assert n * 0.1 / got <= MAX_VIDEO_S
    # a 0.05 s tick takes twice the ticks per frame for the same speed
    assert playback(2 * n, 0.05) == (pytest.approx(speed), 2 * speed)


def test_gauge_ticks_run_from_zero_to_the_car_s_maximum():
    assert gauge_ticks_kmh(20.0) == [0.0, 5.0, 10.0, 15.0, 20.0]
    assert gauge_ticks_kmh(32.0) == [0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 32.0]
    assert gauge_ticks_kmh(10.0)[-1] == 10.0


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
    assert _frame_labels(log, 1) == ["red light seen ahead", "GPS lost", "control: waiting at red light", "no GPS fix",
                                     "EVENT: kidnap"]
