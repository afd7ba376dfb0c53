"""The built vehicle FMUs against the physics of the seed's car (seed-algorithms.md C1, C2)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.scenario import VehicleConfig
from cosim.vehicle import ensure_fmu, open_fmu, open_vehicle
from cosim.world.state import wrap_angle

G = 9.81
L = 2.2


@pytest.fixture(scope="session")
def vehicle_fmus():
    """Both builds of the simple car, built if missing or stale (works on a fresh clone)."""
    return {2: ensure_fmu("vehicle", 2), 3: ensure_fmu("vehicle", 3)}


def car(path, **parameters):
    return open_fmu(path, parameters={"x0": 0.0, "y0": 0.0, "theta0": 0.0, **parameters})


@pytest.mark.parametrize("fmi", [2, 3])
def test_circle_radius_is_wheelbase_over_tan_phi(vehicle_fmus, fmi):
    phi = 0.3
    with open_fmu(vehicle_fmus[fmi], parameters={"x0": 0.0, "y0": 0.0, "theta0": 0.0},
                  fmu_parameters={"phi0": phi, "v0": 2.0}) as c:
        states = [c.step(2.0, 0.0, 0.7, 0.1) for _ in range(300)]
    xy = np.array([[s.x, s.y] for s in states])
    # centre of the circle: to the left of the start, at distance R
    radius = L / math.tan(phi)
    centre = np.array([0.0, radius])
    dist = np.linalg.norm(xy - centre, axis=1)
    assert dist == pytest.approx(np.full(len(dist), radius), abs=1e-9)
    # 60 m driven on a 2 pi R = 42.4 m circle: more than a lap, heading s / R (wrapped)
    assert states[-1].theta == pytest.approx(wrap_angle(60.0 / radius), abs=1e-9)
    assert np.ptp(xy[:, 0]) == pytest.approx(2 * radius, rel=1e-3)


@pytest.mark.parametrize("mu", [0.7, 0.5])
def test_braking_distance_is_v2_over_2_mu_g(vehicle_fmus, mu):
    v0 = 5.0
    with open_fmu(vehicle_fmus[2], parameters={"x0": 0.0, "y0": 0.0, "theta0": 0.0},
                  fmu_parameters={"v0": v0}) as c:
        for _ in range(50):
            s = c.step(0.0, 0.0, mu, 0.1)
    expected = v0 ** 2 / (2 * mu * G)
    assert s.v == 0.0
    assert s.x == pytest.approx(expected, rel=0.02)
    assert s.x == pytest.approx(expected, rel=1e-9)  # exact integration: far better than 2 %


def test_zero_to_five_takes_five_over_a_max(vehicle_fmus):
    with car(vehicle_fmus[2]) as c:
        dt = 0.01
        t = 0.0
        while c.step(5.0, 0.0, 0.7, dt).v < 5.0 - 1e-12:
            t += dt
            assert t < 10
        t += dt
    assert t == pytest.approx(5.0 / 3.3, abs=dt)
    # within one step: mean acceleration over the first 1.5 s is exactly a_max
    with car(vehicle_fmus[2]) as c:
        s = c.step(5.0, 0.0, 0.7, 1.5)
        assert s.v == pytest.approx(3.3 * 1.5, rel=1e-12)
        assert s.a == pytest.approx(3.3, rel=1e-12)


def test_energy_at_constant_speed_falls_by_p0_t(vehicle_fmus):
    with open_fmu(vehicle_fmus[2], parameters={"x0": 0.0, "y0": 0.0, "theta0": 0.0, "energy0": 1e5},
                  fmu_parameters={"v0": 3.0}) as c:
        for _ in range(100):
            s = c.step(3.0, 0.0, 0.7, 0.1)
    assert s.energy_J == pytest.approx(1e5 - 1000.0 * 10.0, abs=1e-6)
    assert s.power_W == pytest.approx(1000.0)


def test_energy_drawn_while_accelerating_is_mass_a_v_plus_p0(vehicle_fmus):
    # 0 -> 3 m/s at 3.3 m/s2: integral of m a v dt = m v^2 / 2, plus P0 t; no regeneration when braking
    with car(vehicle_fmus[2], energy0=1e6) as c:
        s = c.step(3.0, 0.0, 0.7, 2.0)
        assert 1e6 - s.energy_J == pytest.approx(810 * 3.0 ** 2 / 2 + 1000 * 2.0, rel=1e-12)
        e1 = s.energy_J
        s = c.step(0.0, 0.0, 0.7, 2.0)
        assert e1 - s.energy_J == pytest.approx(810 * 3.0 ** 2 / 2 + 1000 * 2.0, rel=1e-12)


def test_empty_battery_stops_the_car_for_good(vehicle_fmus):
    with car(vehicle_fmus[2], energy0=5000.0) as c:
        states = [c.step(5.0, 0.0, 0.7, 0.1) for _ in range(100)]
    v = np.array([s.v for s in states])
    e = np.array([s.energy_J for s in states])
    empty_at = int(np.argmax(e <= 0.0))
    assert e[empty_at] == 0.0 and np.all(e[empty_at:] == 0.0)
    assert v[:empty_at].max() > 1.0          # it was driving
    assert np.all(v[-30:] == 0.0)            # stopped, and stays stopped though v_cmd = 5
    x = np.array([s.x for s in states])
    assert np.all(np.diff(x[-30:]) == 0.0)
    # it braked at mu g once empty (v falls by at most mu g dt per step)
    assert np.all(np.diff(v[empty_at:]) >= -0.7 * G * 0.1 - 1e-9)


def _drive(path, dt, t_end=10.0):
    """A drive with speed and steering changes every 0.5 s (so both step sizes see the same inputs)."""
    with car(path) as c:
        n = int(round(t_end / dt))
        for k in range(n):
            t = k * dt
            phase = int(t / 0.5 + 1e-9)
            v_cmd = [4.0, 5.5, 2.0, 5.0][phase % 4]
            rate = [0.6, -1.5, 0.0, 2.0, -0.4][phase % 5]
            s = c.step(v_cmd, rate, 0.7 if phase % 3 else 0.5, dt)
        return s


def test_pose_does_not_depend_on_the_communication_step(vehicle_fmus):
    coarse = _drive(vehicle_fmus[2], 0.1)
    fine = _drive(vehicle_fmus[2], 0.01)
    assert math.hypot(coarse.x - fine.x, coarse.y - fine.y) < 0.01
    assert abs(coarse.theta - fine.theta) < 1e-3
    assert coarse.v == pytest.approx(fine.v, abs=1e-9)
    assert coarse.energy_J == pytest.approx(fine.energy_J, rel=1e-9)
    assert math.hypot(coarse.x, coarse.y) > 10.0  # it really went somewhere


def test_fmi2_and_fmi3_builds_give_the_same_trajectory(vehicle_fmus):
    a = _drive(vehicle_fmus[2], 0.1)
    b = _drive(vehicle_fmus[3], 0.1)
    assert (a.x, a.y, a.theta, a.phi, a.v, a.energy_J) == (b.x, b.y, b.theta, b.phi, b.v, b.energy_J)


def test_limits_speed_steering_and_no_reverse(vehicle_fmus):
    with car(vehicle_fmus[2], v_max=4.0) as c:
        s = c.step(100.0, 100.0, 0.7, 3.0)
        assert s.v == 4.0
        assert s.phi == pytest.approx(math.pi / 4)
        s = c.step(-3.0, -1.5, 0.7, 0.2)
        assert s.phi == pytest.approx(math.pi / 4 - 0.3)
        s = c.step(-3.0, 0.0, 0.7, 5.0)
        assert s.v == 0.0
        x = s.x
        s = c.step(-3.0, 0.0, 0.7, 1.0)
        assert s.x == x and s.v == 0.0
        assert -math.pi < s.theta <= math.pi


def test_open_vehicle_maps_the_scenario_figures(vehicle_fmus):
    cfg = VehicleConfig(energy_J=123456.0, max_speed_kmh=7.2, fmi_version=3)
    with open_vehicle(cfg, 3.0, -4.0, 4.0, scenario_dir=None) as c:
        s0 = c.state
        assert (s0.x, s0.y, s0.energy_J) == (3.0, -4.0, 123456.0)
        assert s0.theta == pytest.approx(4.0 - 2 * math.pi)  # wrapped
        s = c.step(10.0, 0.0, 0.7, 2.0)
        assert s.v == pytest.approx(2.0)  # 7.2 km/h
        assert c.time_s == pytest.approx(2.0)
        c.reset()
        assert c.state.x == 3.0 and c.time_s == 0.0


@pytest.mark.parametrize("fmi", [2, 3])
def test_braking_and_energy_through_plain_fmpy(vehicle_fmus, fmi):
    """The same physics seen by any FMI importer: fmpy.simulate_fmu, no adapter."""
    from fmpy import simulate_fmu

    r = simulate_fmu(str(vehicle_fmus[fmi]), stop_time=3.0, step_size=0.1, output_interval=0.1,
                     start_values={"v0": 5.0, "v_cmd": 0.0, "mu": 0.5, "energy0": 1e5},
                     output=["x", "v", "energy", "power"])
    assert r["v"][-1] == 0.0
    assert r["x"][-1] == pytest.approx(25.0 / (2 * 0.5 * G), rel=1e-9)
    # the lab's |a| |v|: braking draws m v^2 / 2 too (no regeneration), plus P0 t
    assert r["energy"][-1] == pytest.approx(1e5 - 810 * 5.0 ** 2 / 2 - 1000.0 * 3.0, rel=1e-12)
