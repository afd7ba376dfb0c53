"""Control: path following on the kinematic car (avatar, Stanley, pure pursuit), goal stop, API."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from cosim.control import (ControlError, Controller, KinematicCar, make_controller, path_hash, tune_stp)
from cosim.control import _core, synthetic as sy
from cosim.control.closed_loop import run_closed_loop
from cosim.scenario import ControllerConfig, Scenario, scenario_from_dict
from cosim.world.state import EventFlags, Estimate, wrap_angle

SC = Scenario()
V_MAX = SC.vehicle.max_speed_mps


def drive(path, kind="avatar", stp=0.05, scenario=SC, **kw):
    ctrl = Controller(kind, path, scenario.vehicle, scenario.controller, scenario.simulation.dt_s, stp=stp)
    car = KinematicCar.on_path_start(path, vehicle=scenario.vehicle)
    return ctrl, car, run_closed_loop(ctrl, car, **kw)


def err_stats(log):
    e = np.abs(log.array("cross_track_error_m"))
    return float(np.sqrt(np.mean(e ** 2))), float(e.max())


# ----------------------------------------------------------------------------- geometry helpers
def test_synthetic_paths_are_sampled_at_005_m_with_heading_and_curvature():
    p = sy.u_turn_path(radius_m=6.0, straight_m=15.0)
    assert p.sample_spacing_m == 0.05
    # every 0.05 m, plus the exact end point
    assert np.allclose(np.diff(p.s_m)[:-1], 0.05) and 0 < np.diff(p.s_m)[-1] <= 0.05
    assert np.allclose(np.hypot(*np.diff(p.xy, axis=0).T)[:-1], 0.05, atol=1e-6)
    assert p.length_m == pytest.approx(30 + 6 * math.pi)
    # U-turn: ends heading the other way, 12 m to the left
    assert abs(wrap_angle(p.heading[-1] - math.pi)) < 1e-9
    assert p.xy[-1] == pytest.approx([0.0, 12.0], abs=1e-9)
    assert set(np.round(np.unique(p.curvature), 6)) == {0.0, round(1 / 6, 6)}


def test_kinematic_car_turns_on_radius_L_over_tan_phi_and_respects_limits():
    car = KinematicCar(0, 0, 0, phi=0.3)
    for _ in range(2000):
        car.step(1.0, 0.0)
    radius = SC.vehicle.wheelbase_m / math.tan(0.3)
    # centre of the turning circle is (0, R); every pose lies on it
    assert math.hypot(car.x, car.y - radius) == pytest.approx(radius, rel=2e-2)
    car = KinematicCar(0, 0, 0)
    car.step(100.0, 100.0)
    assert car.v == pytest.approx(SC.vehicle.max_accel_mps2 * 0.1)        # accel limit
    assert car.phi == pytest.approx(SC.vehicle.max_steer_rate_radps * 0.1)  # rate limit
    for _ in range(20):
        car.step(100.0, 100.0)
    assert car.phi == pytest.approx(SC.vehicle.max_steer_rad)
    v0 = car.v
    car.step(0.0, 0.0, mu=0.5)
    assert car.v == pytest.approx(v0 - 0.5 * _core.GRAVITY_MPS2 * 0.1)    # braking limit mu*g


# ----------------------------------------------------------------------------- tracking bounds
@pytest.mark.parametrize("name, path, max_bound, rms_bound", [
    ("straight", sy.straight_path(60.0), 0.005, 0.002),
    ("circle", sy.circle_path(radius_m=12.0), 0.06, 0.02),
    ("s_curve", sy.s_curve_path(radius_m=10.0), 0.06, 0.02),
    ("u_turn", sy.u_turn_path(radius_m=6.0), 0.08, 0.03),
])
def test_avatar_tracks_within_bounds_and_stops_at_goal(name, path, max_bound, rms_bound):
    ctrl, car, log = drive(path, stp=0.05)
    rms, mx = err_stats(log)
    assert log.done, name
    assert mx < max_bound and rms < rms_bound, (name, mx, rms)
    # end of path: stopped within 0.5 m of the goal, speed zero
    assert math.hypot(car.x - path.xy[-1, 0], car.y - path.xy[-1, 1]) < 0.5
    assert car.v <= _core.STANDSTILL_MPS and log.v_cmd[-1] == 0.0 and log.reason[-1] == "goal"
    assert max(log.v) <= V_MAX + 1e-9


@pytest.mark.parametrize("kind, bound", [("stanley", 0.2), ("pure_pursuit", 0.12)])
@pytest.mark.parametrize("path", [sy.circle_path(), sy.s_curve_path(), sy.u_turn_path()], ids=["circle", "s", "u"])
def test_stanley_and_pure_pursuit_follow_too(kind, bound, path):
    ctrl, car, log = drive(path, kind=kind)
    rms, mx = err_stats(log)
    assert log.done and mx < bound, (kind, mx)
    assert math.hypot(car.x - path.xy[-1, 0], car.y - path.xy[-1, 1]) < 0.5


def test_avatar_beats_the_seed_wheel_law_on_a_circle():
    """The distance wheel law has no steady-state offset on a circle; the seed's speed law has one."""
    path = sy.circle_path(radius_m=12.0)
    seed_sc = dataclasses.replace(SC, controller=ControllerConfig(avatar_wheel_law="speed"))
    _, _, log_seed = drive(path, stp=0.05, scenario=seed_sc)
    _, _, log_ours = drive(path, stp=0.05)
    e_seed = np.abs(log_seed.array("cross_track_error_m"))
    e_ours = np.abs(log_ours.array("cross_track_error_m"))
    # steady state on the circle (second half of the lap)
    n = len(e_ours)
    assert e_ours[n // 2: -50].max() < 0.01
    assert e_seed[len(e_seed) // 2: -50].mean() > 3 * e_ours[n // 2: -50].mean()


def test_path_heading_near_pi_is_not_a_curve():
    """Seed weakness: averaging raw atan2 near +-pi looks like a sharp curve and slows the car."""
    path = sy.straight_path(60.0, start_heading_rad=math.pi, start_xy=(100.0, 5.0))
    # headings jitter across the +-pi cut
    path.heading[:] = wrap_angle(math.pi + 1e-4 * np.where(np.arange(len(path)) % 2, 1, -1))
    _, _, log = drive(path)
    assert max(log.v) == pytest.approx(V_MAX)
    assert log.done


def test_restart_from_standstill_does_not_saturate_the_wheel():
    """Seed weakness: theta_id divided by v gave odd multiples of 45 deg after a stop."""
    path = sy.straight_path(30.0)
    ctrl = Controller("avatar", path, SC.vehicle, SC.controller, 0.1, stp=0.05)
    ctrl.step(0.0, Estimate(x=0.0, y=0.02, theta=0.01), EventFlags(), 0.0, 0.0, 0.7)
    assert abs(ctrl.state.steer_target_rad) < 0.3 * SC.vehicle.max_steer_rad
    assert ctrl.state.steer_target_rad < 0  # left of the path, heading left: steer right


def test_noisy_estimate_keeps_tracking_small():
    rng = np.random.default_rng(SC.simulation.seed)
    path = sy.u_turn_path()

    def noisy(car):
        return Estimate(x=car.x + 0.05 * rng.standard_normal(), y=car.y + 0.05 * rng.standard_normal(),
                        theta=car.theta + 0.005 * rng.standard_normal())

    _, _, log = drive(path, stp=0.04, estimate_fn=noisy)
    rms, mx = err_stats(log)
    assert log.done and mx < 0.15 and rms < 0.05


# ----------------------------------------------------------------------------- speed caps
def test_speed_never_above_vehicle_max_nor_estimate_cap_with_one_mps_floor():
    path = sy.straight_path(40.0)
    ctrl = Controller("avatar", path, SC.vehicle, SC.controller, 0.1, stp=0.01)
    car = KinematicCar.on_path_start(path)
    vs = []
    for k in range(150):
        cap = 2.5 if k < 60 else 0.3
        cmd = ctrl.step(k * 0.1, Estimate(x=car.x, y=car.y, theta=car.theta, speed_cap_mps=cap),
                        EventFlags(), car.v, car.phi, 0.7)
        vs.append(cmd.v_cmd)
        car.step(cmd.v_cmd, cmd.steer_rate_cmd)
    vs = np.array(vs)
    assert vs[:60].max() == pytest.approx(2.5)
    assert vs[80:].min() == pytest.approx(1.0)   # the cap never pushes below 1 m/s (seed)
    assert ctrl.state.reason == "energy_cap"


# ----------------------------------------------------------------------------- API
def test_make_controller_kinds_and_stp_handling():
    path = sy.straight_path(10.0)
    with pytest.raises(ControlError, match="tune_stp"):
        make_controller(SC, path)                      # stp "auto" and none given
    c = make_controller(SC, path, stp=0.02)
    assert isinstance(c, Controller) and c.kind == "avatar"
    assert c._params[_core.P_AHEAD_M] == pytest.approx(50 * 0.05)
    sc = scenario_from_dict({"controller": {"kind": "stanley"}})
    assert make_controller(sc, path).kind == "stanley"
    sc = scenario_from_dict({"controller": {"kind": "pure_pursuit", "stp": 0.05}})
    assert make_controller(sc, path).kind == "pure_pursuit"
    with pytest.raises(ControlError, match="stp"):
        make_controller(SC, path, stp=0.0)
    with pytest.raises(ControlError, match="kind"):
        Controller("bang_bang", path, SC.vehicle, SC.controller, 0.1)
    bad = dataclasses.replace(path, xy=path.xy[:1], heading=path.heading[:1], s_m=path.s_m[:1])
    with pytest.raises(ControlError, match="N >= 2"):
        make_controller(SC, bad, stp=0.05)
    nan = dataclasses.replace(path, xy=np.where(np.arange(len(path))[:, None] == 3, np.nan, path.xy))
    with pytest.raises(ControlError, match="NaN"):
        make_controller(SC, nan, stp=0.05)


def test_state_is_logged_and_replace_path_follows_the_new_path():
    path = sy.straight_path(30.0)
    fixed = dataclasses.replace(SC, controller=dataclasses.replace(SC.controller, stp=0.05))
    ctrl = make_controller(fixed, path)
    car = KinematicCar.on_path_start(path)
    for k in range(50):
        x_seen, v_seen = car.x, car.v
        cmd = ctrl.step(k * 0.1, Estimate(x=car.x, y=car.y, theta=car.theta), EventFlags(), car.v, car.phi, 0.7)
        car.step(cmd.v_cmd, cmd.steer_rate_cmd)
    st = ctrl.state
    # the avatar: 1/stp = 20 samples ahead, or the 0.5 s lead at the car's speed when farther
    ahead_m = max(20 * 0.05, v_seen * SC.controller.avatar_min_lead_s)
    assert st.kind == "avatar" and st.path_index > 0 and st.avatar_index == st.path_index + round(ahead_m / 0.05)
    assert st.remaining_m == pytest.approx(30.0 - x_seen, abs=1e-9)
    assert st.cross_track_error_m == pytest.approx(0.0, abs=1e-9) and st.reason == "cruise"
    # kidnapped 10 m to the side: a new path from there, heading along +x, 3 m lateral offset at the start
    car = KinematicCar(car.x, 10.0, 0.0, v=car.v)
    new = sy.path_from_pieces([sy.line(25.0)], start_xy=(car.x, 10.0))
    ctrl.replace_path(new)
    log = run_closed_loop(ctrl, car, max_time_s=60)
    assert log.done
    assert car.x == pytest.approx(new.xy[-1, 0], abs=0.5) and car.y == pytest.approx(10.0, abs=0.05)


def test_an_auto_look_ahead_is_tuned_again_for_each_new_path_once_and_a_fixed_one_is_kept(monkeypatch):
    """stp "auto": the first path's look-ahead comes from the caller, each replanned path gets its own
    (tune_stp's choice for that path), tuned once per path; a scenario's number stays through a replan."""
    from cosim.control import factory
    tunings = []
    real_tune = factory.tune_stp

    def counted(path, scenario):
        tunings.append(path_hash(path))
        return real_tune(path, scenario, workers=1, candidates=[0.01, 0.02, 0.05, 0.1])
    monkeypatch.setattr(factory, "tune_stp", counted)
    monkeypatch.setattr(factory, "_TUNED", factory.OrderedDict())
    straight = sy.straight_path(30.0)
    ctrl = make_controller(SC, straight, stp=0.006)
    assert ctrl.stp == 0.006 and tunings == []
    # a lane change (two opposite 15 deg arcs of 12 m radius)
    change = sy.path_from_pieces([sy.line(5.0), sy.arc(12.0, math.radians(15)), sy.arc(12.0, -math.radians(15)),
                                  sy.line(10.0)])
    ctrl.replace_path(change)
    expected = real_tune(change, SC, workers=1, candidates=[0.01, 0.02, 0.05, 0.1]).stp
    assert ctrl.stp == expected != 0.006 and tunings == [path_hash(change)]
    ctrl.replace_path(straight)
    ctrl.replace_path(change)   # seen before: no second tuning
    assert ctrl.stp == expected and len(tunings) == 2
    fixed = dataclasses.replace(SC, controller=dataclasses.replace(SC.controller, stp=0.05))
    kept = make_controller(fixed, straight)
    kept.replace_path(change)
    assert kept.stp == 0.05 and len(tunings) == 2


def test_path_hash_is_stable_and_geometry_sensitive():
    a, b = sy.u_turn_path(), sy.u_turn_path()
    assert path_hash(a) == path_hash(b)
    assert path_hash(a) != path_hash(sy.u_turn_path(radius_m=6.5))
    from cosim.control import tuning_key
    heavier = dataclasses.replace(SC, vehicle=dataclasses.replace(SC.vehicle, wheelbase_m=2.7))
    assert tuning_key(a, SC) == tuning_key(b, Scenario())
    assert tuning_key(a, SC) != tuning_key(a, heavier)


def test_tune_stp_picks_the_least_max_error_and_workers_agree():
    path = sy.u_turn_path(radius_m=6.0, straight_m=8.0)
    cands = [0.01, 0.02, 0.03, 0.04, 0.05, 0.07, 0.1]
    t1 = tune_stp(path, SC, workers=1, candidates=cands)
    assert [t.stp for t in t1.table] == cands
    finished = [t for t in t1.table if t.reached_goal]
    assert t1.stp in cands and t1.tracking_error_m == min(t.max_error_m for t in finished)
    assert t1.seconds > 0 and t1.workers == 1
    # a 20 m look-ahead cuts the U-turn: far worse than the chosen one
    assert t1.table[0].max_error_m > 3 * t1.tracking_error_m
    t2 = tune_stp(path, SC, workers=2, candidates=cands)
    assert t2.stp == t1.stp and t2.table == t1.table and t2.workers == 2
    # the whole-path loop is the controller: its figure matches a closed-loop run, noise-free
    t0 = tune_stp(path, SC, workers=1, candidates=[t1.stp], position_sigma_m=0, heading_sigma_rad=0)
    _, _, log = drive(path, stp=t1.stp)
    assert t0.table[0].max_error_m == pytest.approx(err_stats(log)[1], rel=1e-6)
    assert t0.table[0].time_to_goal_s == pytest.approx(log.end_time_s + 0.1, abs=0.11)


def test_tune_stp_default_grid_is_the_seeds():
    from cosim.control import seed_candidates
    c = seed_candidates()
    assert len(c) == 100 and c[0] == 0.001 and c[-1] == 0.1
    with pytest.raises(ControlError):
        tune_stp(sy.straight_path(5.0), SC, candidates=[0.0])


def test_short_look_ahead_stays_stable_at_full_speed_with_noise():
    """A 0.5 m look-ahead at 20 km/h oscillated and left the road before the avatar kept a 0.5 s lead."""
    rng = np.random.default_rng(3)
    path = sy.straight_path(80.0)

    def noisy(car):
        return Estimate(x=car.x + 0.05 * rng.standard_normal(), y=car.y + 0.05 * rng.standard_normal(),
                        theta=car.theta + 0.005 * rng.standard_normal())

    _, _, log = drive(path, stp=0.1, estimate_fn=noisy)
    assert log.done and max(log.v) == pytest.approx(V_MAX)
    assert err_stats(log)[1] < 0.1


def test_stanley_follows_the_front_axle_trace_so_the_rear_axle_stays_on_the_path():
    """On the rear-axle path itself Stanley would cut a 6 m U-turn by about L^2/(2R) = 0.4 m."""
    _, _, log = drive(sy.u_turn_path(radius_m=6.0), kind="stanley")
    e = log.array("cross_track_error_m")
    assert np.abs(e).max() < 0.2 and np.sqrt(np.mean(e ** 2)) < 0.05


def test_far_from_the_path_the_car_stops_instead_of_chasing_it():
    path = sy.straight_path(50.0)
    ctrl = make_controller(SC, path, stp=0.05)
    car = KinematicCar.on_path_start(path)
    for k in range(40):
        cmd = ctrl.step(k * 0.1, Estimate(x=car.x, y=car.y, theta=car.theta), EventFlags(), car.v, car.phi, 0.7)
        car.step(cmd.v_cmd, cmd.steer_rate_cmd)
    assert car.v > 4
    jumped = Estimate(x=car.x, y=car.y + SC.controller.off_path_stop_m + 1.0, theta=car.theta)
    reasons = []
    for k in range(40, 80):
        cmd = ctrl.step(k * 0.1, jumped, EventFlags(), car.v, car.phi, 0.7)
        reasons.append(cmd.reason)
        car.step(cmd.v_cmd, cmd.steer_rate_cmd)
    assert car.v == 0.0 and set(reasons) == {"off_path"} and not cmd.done


def test_tune_stp_default_workers_and_noise_runs():
    path = sy.s_curve_path(radius_m=8.0, straight_m=5.0)
    cands = [0.02, 0.04, 0.06, 0.08]
    auto = tune_stp(path, SC, candidates=cands)            # small job: stays in this process
    one = tune_stp(path, SC, workers=1, candidates=cands)
    assert auto.workers == 1 and auto.table == one.table
    single = tune_stp(path, SC, workers=1, candidates=cands, noise_runs=1)
    assert single.table != one.table                        # three realisations are averaged
    with pytest.raises(ControlError):
        tune_stp(path, SC, candidates=cands, noise_runs=0)


def test_goal_stop_with_a_car_whose_speed_ramps_within_the_tick():
    """The vehicle FMU ramps its speed within a step (covers the mean speed); the goal stop still holds."""
    path = sy.s_curve_path()
    ctrl = make_controller(SC, path, stp=0.05)
    car = KinematicCar.on_path_start(path, speed_ramp=True)
    log = run_closed_loop(ctrl, car)
    assert log.done and math.hypot(car.x - path.xy[-1, 0], car.y - path.xy[-1, 1]) < 0.5
    assert err_stats(log)[1] < 0.06
    one = KinematicCar(0, 0, 0, v=2.0, speed_ramp=True)
    one.step(1.5, 0.0)
    assert one.x == pytest.approx(0.5 * (2.0 + 1.5) * 0.1)
