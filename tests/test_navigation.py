"""Navigation estimator: EKF (fast and filterpy reference), UKF, gating, kidnap, breakups, latency, energy cap.

Truth is the seed's kinematic car (explicit Euler, C1) driving the seed's Z-shaped
path with a pure-pursuit follower (cosim.navigation.synthetic); the sensors are
the real SensorSuite on an open synthetic grid.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import chi2

from cosim.navigation import (
    EstimatorError, FastEKF, FilterpyEKF, PathProgress, SensorSuite, energy_speed_cap_mps, make_estimator)
from cosim.navigation.synthetic import drive, open_grid, reference_path
from cosim.scenario import scenario_from_dict
from cosim.world.state import TrafficSnapshot, VehicleState, wrap_angle

HIGH_NOISE = dict(gps_sigma_m=1.0, compass_sigma_rad=0.05, odometry_drift_m=0.02, visual_odometry_sigma_rad=0.005)
TRUTH = drive(400)          # 120 m of the Z at 3 m/s


def scenario(seed: int = 1, sensors: dict | None = None, navigation: dict | None = None, events: dict | None = None):
    return scenario_from_dict({"simulation": {"seed": seed}, "sensors": sensors or {},
                               "navigation": navigation or {}, "events": events or {}})


def run(sc, truth=TRUTH, filter=None, initial_pose=None, P0=None, path=None, energy_J=5e6):
    """Drive ``truth`` through the sensors and an estimator; per tick: estimates, covariances, fixes, flags."""
    suite = SensorSuite(open_grid(), sc, path)
    est = make_estimator(sc, tuple(truth[0, :3]) if initial_pose is None else initial_pose,
                         initial_covariance=P0, path=path, filter=filter)
    snap = TrafficSnapshot()
    X, P, G, info = [], [], [], []
    for k, (x, y, th, v) in enumerate(truth):
        r = suite.measure(k, VehicleState(x, y, th, v=v, energy_J=energy_J), snap)
        e = est.step(r)
        X.append((e.x, e.y, e.theta))
        P.append(e.covariance)
        G.append(r.gps_xy if r.gps_xy is not None else (np.nan, np.nan))
        info.append((e.kidnap_detected, e.gps_used, e.gps_rejected, r.flags.gps_lost, e.speed_cap_mps))
    return np.array(X), np.array(P), np.array(G), info


def pos_err(X, truth=TRUTH):
    return np.hypot(X[:, 0] - truth[:, 0], X[:, 1] - truth[:, 1])


def rms(a):
    return float(np.sqrt(np.nanmean(np.asarray(a) ** 2)))


@pytest.mark.parametrize("noise", [{}, HIGH_NOISE], ids=["normal", "high"])
@pytest.mark.parametrize("filt", ["ekf", "ukf"])
def test_rmse_below_gps_sigma_and_raw_gps(noise, filt):
    sc = scenario(sensors=noise)
    X, _, G, _ = run(sc, filter=filt)
    sigma = sc.sensors.gps_sigma_m
    ekf_rmse, gps_rmse = rms(pos_err(X)), rms(pos_err(G))
    assert ekf_rmse < sigma
    assert ekf_rmse < 0.6 * gps_rmse
    theta_err = wrap_angle(X[:, 2] - TRUTH[:, 2])
    assert rms(theta_err) < sc.sensors.compass_sigma_rad


def test_fast_ekf_matches_filterpy_tick_by_tick():
    """Same readings into both: state and covariance agree to 1e-9 through breakups, gating and a kidnap."""
    truth = TRUTH.copy()
    truth[250:, 0] += 8.0                        # a kidnap: the true pose jumps 8 m
    sc = scenario(seed=7, events={"gps_breakup_zones": [[(30, 5), (45, 5), (45, -10), (30, -10)]],
                                  "random_breakup_probability": 0.02, "random_breakup_duration_s": 0.5})
    suite = SensorSuite(open_grid(), sc)
    fast = make_estimator(sc, tuple(truth[0, :3]), filter="ekf")
    ref = make_estimator(sc, tuple(truth[0, :3]), filter="ekf_filterpy")
    assert isinstance(fast.core, FastEKF) and isinstance(ref.core, FilterpyEKF)
    kidnaps = 0
    for k, (x, y, th, v) in enumerate(truth):
        r = suite.measure(k, VehicleState(x, y, th, v=v, energy_J=1e6), TrafficSnapshot())
        a, b = fast.step(r), ref.step(r)
        assert a.kidnap_detected == b.kidnap_detected and a.gps_used == b.gps_used
        kidnaps += a.kidnap_detected
        assert np.allclose([a.x, a.y, a.theta], [b.x, b.y, b.theta], rtol=0, atol=1e-9), k
        assert np.allclose(a.covariance, b.covariance, rtol=0, atol=1e-9), k
    assert kidnaps == 1


def test_wrong_initial_position_converges_within_30_ticks():
    sc = scenario(seed=3)
    sigma = sc.sensors.gps_sigma_m
    start = (TRUTH[0, 0] + 0.8, TRUTH[0, 1] - 0.6, TRUTH[0, 2] + 0.05)
    # a covariance that admits the error: the EKF converges by itself, no reset
    X, _, _, info = run(sc, initial_pose=start, P0=np.diag([0.5, 0.5, 0.01]))
    err = pos_err(X)
    assert np.all(err[30:60] < 2 * sigma)
    assert not any(i[0] for i in info)
    # the default (confident) covariance: the fixes are gated, then agree -> reset to GPS (a kidnap)
    X, _, _, info = run(sc, initial_pose=start)
    err = pos_err(X)
    assert np.all(err[30:60] < 2 * sigma)
    assert [k for k, i in enumerate(info) if i[0]] == [2]


def test_breakup_covariance_grows_then_shrinks():
    # a breakup zone over part of the first leg (x 10..20 m)
    sc = scenario(seed=5, events={"gps_breakup_zones": [[(10, 3), (20, 3), (20, -3), (10, -3)]]})
    _, P, _, info = run(sc)
    lost = np.array([i[3] for i in info])
    ticks = np.flatnonzero(lost)
    assert len(ticks) > 20 and np.all(np.diff(ticks) == 1)
    a, b = ticks[0], ticks[-1]
    tr = np.trace(P[:, :2, :2], axis1=1, axis2=2)
    assert np.all(np.diff(tr[a:b + 1]) > 0)               # grows monotonically while there is no fix
    assert tr[b] > 3 * tr[a - 1]
    assert tr[b + 1] < tr[b] and tr[b + 10] < 0.5 * tr[b]  # shrinks once fixes are back
    assert all(not i[1] for i in info[a:b + 1])


@pytest.mark.slow
@pytest.mark.parametrize("filt", ["ekf", "ukf"])
def test_nees_inside_chi_square_band_monte_carlo(filt):
    """50 seeded runs from initial errors drawn from P0: the mean NEES per tick stays in the 95% band."""
    runs, ticks = 50, 200
    truth = TRUTH[:ticks]
    base = scenario()
    s = base.sensors
    P0 = np.diag([s.gps_sigma_m ** 2, s.gps_sigma_m ** 2, s.compass_sigma_rad ** 2])
    rng = np.random.default_rng(2024)
    nees = np.zeros((runs, ticks))
    for m in range(runs):
        start = truth[0, :3] + rng.multivariate_normal(np.zeros(3), P0)
        X, P, _, _ = run(scenario(seed=100 + m), truth=truth, initial_pose=tuple(start), P0=P0, filter=filt)
        e = np.c_[X[:, 0] - truth[:, 0], X[:, 1] - truth[:, 1], wrap_angle(X[:, 2] - truth[:, 2])]
        nees[m] = np.einsum("ni,nij,nj->n", e, np.linalg.inv(P), e)
    lo, hi = chi2.ppf([0.025, 0.975], 3 * runs) / runs
    mean_per_tick = nees.mean(axis=0)
    inside = (mean_per_tick > lo) & (mean_per_tick < hi)
    assert inside.mean() >= 0.9, (lo, hi, mean_per_tick.min(), mean_per_tick.max())
    assert lo < nees.mean() < hi


@pytest.mark.parametrize("filt", ["ekf", "ukf"])
def test_kidnap_detected_within_5_ticks_and_recovers(filt):
    truth = TRUTH.copy()
    jump_tick = 150
    truth[jump_tick:, :2] += (6.0, -4.0)
    sc = scenario(seed=11)
    X, _, _, info = run(sc, truth=truth, filter=filt)
    detected = [k for k, i in enumerate(info) if i[0]]
    assert len(detected) == 1 and jump_tick <= detected[0] < jump_tick + 5
    err = pos_err(X, truth)
    assert np.all(err[detected[0] + 10:] < 2 * sc.sensors.gps_sigma_m)


def test_single_outliers_are_gated_not_kidnaps():
    sc = scenario(seed=4)
    suite = SensorSuite(open_grid(), sc)
    est = make_estimator(sc, tuple(TRUTH[0, :3]))
    rejected = 0
    for k, (x, y, th, v) in enumerate(TRUTH[:200]):
        r = suite.measure(k, VehicleState(x, y, th, v=v, energy_J=1e6), TrafficSnapshot())
        if k % 20 == 10 and r.gps_xy is not None:       # multipath: a fix 5 m off, once
            r.gps_xy = r.gps_xy + (5.0, 0.0)
        e = est.step(r)
        rejected += e.gps_rejected
        assert not e.kidnap_detected
        assert math.hypot(e.x - x, e.y - y) < 0.3
    assert rejected == 10


def test_gate_is_scipys_chi_square_quantile_bit_for_bit():
    """The gate loads scipy.special alone; its quantile is scipy.stats.chi2.ppf's own, so logs stay the same."""
    from scipy.stats import chi2

    from cosim.navigation.estimator import chi2_quantile

    for p in np.concatenate([np.linspace(0.5, 0.999999, 2001), [0.9, 0.95, 0.99, 0.997, 0.999]]):
        for dof in (1, 3):
            assert chi2_quantile(float(p), dof) == float(chi2.ppf(p, dof))
    assert chi2_quantile(0.99, 3) == pytest.approx(11.3449, abs=1e-4)     # a table's value


def test_gps_latency_compensated():
    """A fix measured 0.5 s ago (1.5 m behind at 3 m/s) is carried forward by dead reckoning."""
    sc = scenario(seed=2, sensors={"gps_latency_s": 0.5})
    X, _, _, info = run(sc)
    assert sum(i[2] for i in info) == 0            # none gated
    assert rms(pos_err(X)) < sc.sensors.gps_sigma_m


@pytest.mark.parametrize("filt", ["ekf", "ukf"])
def test_low_gps_rate_still_beats_raw_gps(filt):
    sc = scenario(seed=2, sensors={"gps_rate_hz": 1.0})
    X, _, G, info = run(sc, filter=filt)
    fixes = np.isfinite(G[:, 0]).sum()
    assert fixes == 40                               # 400 ticks at 1 Hz
    assert rms(pos_err(X)) < rms(pos_err(G))


def test_energy_speed_cap():
    # the seed's ratio E / (P0 * time left at 1 m/s), from the distance left: never negative
    assert energy_speed_cap_mps(5e6, 1000.0, 1000.0, 100.0) == pytest.approx(5.0)
    assert energy_speed_cap_mps(5e6, 100.0, 1000.0, 20 / 3.6) == pytest.approx(20 / 3.6)
    assert energy_speed_cap_mps(0.0, 100.0, 1000.0, 5.0) == 0.0
    assert energy_speed_cap_mps(-5.0, 100.0, 1000.0, 5.0) == 0.0
    assert energy_speed_cap_mps(1e3, 0.0, 1000.0, 5.0) == pytest.approx(1.0)   # distance floored at 1 m
    caps = [energy_speed_cap_mps(e, 200.0, 1000.0, 50.0) for e in np.linspace(0, 1e6, 11)]
    assert np.all(np.diff(caps) > 0) and min(caps) >= 0


def test_speed_cap_from_path_progress():
    path = reference_path()
    sc = scenario()
    _, _, _, info = run(sc, path=path, energy_J=2e5)
    caps = np.array([i[4] for i in info])
    # 2e5 J over ~126 m left at 1000 W -> 1.6 m/s at the start, rising as the distance left falls
    assert caps[0] == pytest.approx(2e5 / path.length_m / 1000.0, rel=0.02)
    assert np.all(np.diff(caps) >= -1e-9)
    _, _, _, info = run(sc, energy_J=2e5)
    assert info[0][4] == pytest.approx(sc.vehicle.max_speed_mps)    # no path: only the zone maximum


def test_path_progress_monotone():
    prog = PathProgress(reference_path())
    left = [prog.update(x, y) for x, y, _, _ in TRUTH[:300]]
    assert np.all(np.diff(left) <= 1e-9) and left[0] == pytest.approx(prog.length_m, abs=0.1)


def test_make_estimator_errors():
    sc = scenario()
    with pytest.raises(EstimatorError, match="unknown filter"):
        make_estimator(sc, (0, 0, 0), filter="particle")
    with pytest.raises(EstimatorError, match="initial_pose"):
        make_estimator(sc, (0, 0))
    with pytest.raises(EstimatorError, match="positive-definite"):
        make_estimator(sc, (0, 0, 0), initial_covariance=np.diag([1.0, -1.0, 1.0]))


def test_speed_cap_obeys_the_speed_limit_flag_and_empty_battery():
    sc = scenario()
    suite = SensorSuite(open_grid(), sc)
    est = make_estimator(sc, tuple(TRUTH[0, :3]), path=reference_path())
    r = suite.measure(0, VehicleState(*TRUTH[0, :3], v=3.0, energy_J=1e7), TrafficSnapshot())
    assert est.step(r).speed_cap_mps == pytest.approx(sc.vehicle.max_speed_mps)
    r = suite.measure(1, VehicleState(*TRUTH[1, :3], v=3.0, energy_J=1e7), TrafficSnapshot())
    r.flags.speed_limit, r.flags.speed_limit_mps = True, 2.5
    assert est.step(r).speed_cap_mps == pytest.approx(2.5)
    r = suite.measure(2, VehicleState(*TRUTH[2, :3], v=3.0, energy_J=0.0), TrafficSnapshot())
    assert r.flags.energy_empty
    assert est.step(r).speed_cap_mps == 0.0


@pytest.mark.parametrize("filt", ["ekf", "ekf_filterpy", "ukf"])
def test_reset_pose(filt):
    sc = scenario()
    est = make_estimator(sc, (0.0, 0.0, 0.0), filter=filt)
    est.reset_pose(5.0, -2.0, 3.0)
    assert np.allclose(est.x, [5.0, -2.0, 3.0])
    assert np.allclose(np.diag(est.P), [1.0, 1.0, 0.01])
    est.reset_pose(1.0, 1.0, 7.0, covariance=np.eye(3) * 0.04)
    assert est.x[2] == pytest.approx(7.0 - 2 * math.pi) and np.allclose(est.P, np.eye(3) * 0.04)
