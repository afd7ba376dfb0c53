"""The second vehicle (dynamic bicycle, other variable names) swapped in through the scenario's map."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from cosim.scenario import load_scenario
from cosim.vehicle import FmuInterfaceError, ensure_fmu, open_fmu, open_vehicle

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "scenarios" / "track_heavy_car.toml"
G = 9.81
MASS, L, LR, CF, CR = 1500.0, 2.7, 1.35, 90000.0, 100000.0


@pytest.fixture(scope="session")
def heavy():
    sc = load_scenario(SCENARIO)
    return sc, {2: ensure_fmu("dynamic_bicycle", 2), 3: ensure_fmu("dynamic_bicycle", 3)}


def _car(heavy, fmi=2, **fmu_parameters):
    sc, paths = heavy
    return open_fmu(paths[fmi], variables=sc.vehicle.variables, parameters={"x0": 0.0, "y0": 0.0, "theta0": 0.0},
                    fmu_parameters=fmu_parameters)


def _steady_radius(car, v, delta, dt=0.1):
    """Steer to delta at 1 rad/s, hold it for 60 s at speed v; radius of the last 20 s (circle fit)."""
    for _ in range(int(round(delta / dt))):
        car.step(v, 1.0, 0.7, dt)
    xy = np.array([(s.x, s.y) for s in (car.step(v, 0.0, 0.7, dt) for _ in range(int(60 / dt)))])[-int(20 / dt):]
    a = np.c_[2 * xy, np.ones(len(xy))]
    c = np.linalg.lstsq(a, (xy ** 2).sum(1), rcond=None)[0]
    return math.sqrt(c[2] + c[0] ** 2 + c[1] ** 2), car.state


def test_scenario_opens_the_heavy_car_through_the_variable_map(heavy):
    sc, _ = heavy
    assert sc.vehicle.fmu.endswith("dynamic-bicycle-fmi2.fmu") and sc.vehicle.variables["x"] == "pos_x"
    with open_vehicle(sc.vehicle, 15.0, 60.0, math.pi / 2, scenario_dir=SCENARIO.parent) as car:
        s0 = car.state
        assert (s0.x, s0.y, s0.theta, s0.energy_J) == (15.0, 60.0, math.pi / 2, 2e6)
        for _ in range(50):
            s = car.step(10.0, 0.0, 0.7, 0.1)
        assert s.x == pytest.approx(15.0, abs=1e-9) and s.y > 60.0 + 15.0
        # 20 km/h from the scenario, heavier and hungrier: (m |a| v + P0) dt
        assert s.v == pytest.approx(20 / 3.6)
        assert 2e6 - s.energy_J == pytest.approx(1500 * (20 / 3.6) ** 2 / 2 + 1500 * 5.0, rel=1e-6)


def test_our_names_do_not_fit_without_the_map(heavy):
    _, paths = heavy
    with pytest.raises(FmuInterfaceError) as e:
        open_fmu(paths[2], parameters={"x0": 0.0, "y0": 0.0, "theta0": 0.0})
    msg = str(e.value)
    for ours in ("v_cmd", "mu", "x", "theta", "energy", "x0"):
        assert f"has no variable '{ours}'" in msg
    assert "[vehicle.variables]" in msg


def test_low_speed_is_kinematic(heavy):
    with _car(heavy, start_speed=0.8) as car:
        radius, s = _steady_radius(car, 0.8, 0.3)
    assert radius == pytest.approx(L / math.tan(s.phi), rel=1e-6)


def test_speed_understeers_as_linear_tyres_predict(heavy):
    v, delta = 10.0, 0.1
    with _car(heavy, start_speed=v) as car:
        radius, s = _steady_radius(car, v, delta)
    understeer_gradient = MASS * (LR / CF - (L - LR) / CR) / L  # rad per m/s2
    linear = (L + understeer_gradient * v ** 2) / math.tan(s.phi)
    assert radius == pytest.approx(linear, rel=0.01)
    assert radius > 1.02 * L / math.tan(s.phi)  # clearly not the kinematic circle


def test_lateral_acceleration_is_friction_limited(heavy):
    v = 12.0
    with _car(heavy, start_speed=v) as car:
        radius, _ = _steady_radius(car, v, 0.3)
    assert v ** 2 / radius <= 0.7 * G * 1.01
    assert v ** 2 / radius > 0.9 * 0.7 * G


@pytest.mark.parametrize("mu", [0.7, 0.5])
def test_braking_distance(heavy, mu):
    with _car(heavy, start_speed=8.0) as car:
        for _ in range(40):
            s = car.step(0.0, 0.0, mu, 0.1)
    assert s.v == 0.0
    assert s.x == pytest.approx(8.0 ** 2 / (2 * mu * G), rel=0.02)


def _drive(heavy, fmi, dt):
    with _car(heavy, fmi) as car:
        for k in range(int(round(10.0 / dt))):
            phase = int(k * dt / 0.5 + 1e-9)
            s = car.step([6.0, 10.0, 3.0, 8.0][phase % 4], [0.5, -1.0, 0.0, 1.0, -0.3][phase % 5], 0.7, dt)
        return s


def test_pose_independent_of_step_and_fmi_version(heavy):
    a, b, c = _drive(heavy, 2, 0.1), _drive(heavy, 2, 0.01), _drive(heavy, 3, 0.1)
    assert math.hypot(a.x - b.x, a.y - b.y) < 0.01
    assert (a.x, a.y, a.theta, a.v, a.energy_J) == (c.x, c.y, c.theta, c.v, c.energy_J)
    assert math.hypot(a.x, a.y) > 20.0


def test_empty_battery_stops_it(heavy):
    with _car(heavy, battery_capacity=6000.0) as car:
        states = [car.step(8.0, 0.0, 0.7, 0.1) for _ in range(80)]
    assert states[-1].energy_J == 0.0 and all(s.v == 0.0 for s in states[-20:])
    assert max(s.v for s in states) > 2.0


def test_builtin_model_names_and_build_paths_resolve_to_built_fmus(heavy, tmp_path, monkeypatch):
    from cosim import paths
    from cosim.vehicle import resolve_fmu_path

    _, built = heavy
    assert resolve_fmu_path("builtin:dynamic_bicycle", 3) == built[3]
    assert resolve_fmu_path("../fmu/build/dynamic-bicycle-fmi2.fmu", 2, SCENARIO.parent) == built[2]
    assert resolve_fmu_path("other.fmu", 2, tmp_path) == tmp_path / "other.fmu"
    # a build path that does not exist yet is built on demand
    monkeypatch.setattr(paths, "FMU_BUILD_DIR", tmp_path / "build")
    p = resolve_fmu_path(str(tmp_path / "build" / "dynamic-bicycle-fmi2.fmu"), 2)
    assert p.is_file() and p.parent == tmp_path / "build"
