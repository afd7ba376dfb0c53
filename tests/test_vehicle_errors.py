"""Every way a vehicle FMU can be unusable gives a clear error naming the thing and the fix."""

from __future__ import annotations

import zipfile
from types import SimpleNamespace
from pathlib import Path

import pytest

from cosim.errors import CosimError
from cosim.scenario import VehicleConfig
from cosim.vehicle import (Fmi2VehicleFMU, Fmi3VehicleFMU, FmuCallError, FmuFileError, FmuInterfaceError,
                           VehicleFMU, VehicleFmuError, ensure_fmu, fmu_class, inspect_fmu, open_fmu, open_vehicle)

START = {"x0": 0.0, "y0": 0.0, "theta0": 0.0}


@pytest.fixture(scope="session")
def fmu2() -> Path:
    return ensure_fmu("vehicle", 2)


@pytest.fixture(scope="session")
def fmu3() -> Path:
    return ensure_fmu("vehicle", 3)


def rewrite(src: Path, dst: Path, xml=None, rename=None, drop=()) -> Path:
    """Copy an FMU, transforming its modelDescription text and renaming or dropping members."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for name in zin.namelist():
            if name in drop:
                continue
            data = zin.read(name)
            if name == "modelDescription.xml" and xml is not None:
                data = xml(data.decode()).encode()
            zout.writestr(rename(name) if rename else name, data)
    return dst


def test_missing_file(tmp_path):
    with pytest.raises(FmuFileError, match="no such file.*cosim build-fmu"):
        open_fmu(tmp_path / "nope.fmu", parameters=START)


def test_not_a_zip(tmp_path):
    p = tmp_path / "car.fmu"
    p.write_text("this is not an FMU")
    with pytest.raises(FmuFileError, match="not an FMU.*zip archive"):
        open_fmu(p, parameters=START)


def test_zip_without_model_description(tmp_path, fmu2):
    p = rewrite(fmu2, tmp_path / "car.fmu", drop=("modelDescription.xml",))
    with pytest.raises(FmuFileError, match="no modelDescription.xml"):
        open_fmu(p, parameters=START)


def test_broken_model_description(tmp_path, fmu2):
    p = rewrite(fmu2, tmp_path / "car.fmu", xml=lambda s: s[: len(s) // 2])
    with pytest.raises(FmuFileError, match="invalid modelDescription.xml"):
        open_fmu(p, parameters=START)


@pytest.mark.parametrize("which", [2, 3])
def test_open_fmu_picks_the_class_of_the_fmi_version(fmu2, fmu3, which):
    with open_fmu(fmu2 if which == 2 else fmu3, parameters=START) as car:
        assert type(car) is {2: Fmi2VehicleFMU, 3: Fmi3VehicleFMU}[which]
        assert car.fmi_version == car.interface.fmi_version == which
        assert car.step(1.0, 0.0, 0.7, 0.1).v > 0


def test_fmu_class_refuses_other_fmi_versions():
    assert fmu_class(SimpleNamespace(fmiVersion="2.0")) is Fmi2VehicleFMU
    assert fmu_class(SimpleNamespace(fmiVersion="3.0-beta")) is Fmi3VehicleFMU
    with pytest.raises(FmuFileError, match=r"car.fmu: FMI 1.0 is not supported; export it as FMI 2.0 or 3.0"):
        fmu_class(SimpleNamespace(fmiVersion="1.0"), where="car.fmu")


def test_the_common_base_is_not_an_fmu_by_itself(fmu2):
    with pytest.raises(TypeError, match="abstract"):
        VehicleFMU(fmu2, inspect_fmu(fmu2), parameters=START)


def test_model_exchange_only(tmp_path, fmu2):
    def to_me(s: str) -> str:
        start = s.index("<CoSimulation")
        end = s.index("</CoSimulation>", start) + len("</CoSimulation>")
        return s[:start] + '<ModelExchange modelIdentifier="vehicle"/>' + s[end:]

    p = rewrite(fmu2, tmp_path / "car.fmu", xml=to_me)
    with pytest.raises(FmuFileError, match="Model Exchange only.*Co-Simulation"):
        open_fmu(p, parameters=START)


@pytest.mark.parametrize("which", [2, 3])
def test_binary_for_another_platform(tmp_path, fmu2, fmu3, which):
    src = fmu2 if which == 2 else fmu3
    folder = "win64" if which == 2 else "x86_64-windows"
    p = rewrite(src, tmp_path / "car.fmu",
                rename=lambda n: f"binaries/{folder}/vehicle.dll" if n.startswith("binaries/") else n)
    with pytest.raises(FmuFileError, match=f"no binary for this platform.*the FMU has {folder}"):
        open_fmu(p, parameters=START)


def test_binary_that_does_not_load(tmp_path, fmu2):
    with zipfile.ZipFile(fmu2) as z:
        lib = next(n for n in z.namelist() if n.startswith("binaries/"))
    p = tmp_path / "car.fmu"
    with zipfile.ZipFile(fmu2) as zin, zipfile.ZipFile(p, "w") as zout:
        for n in zin.namelist():
            zout.writestr(n, b"\x7fELF garbage" if n == lib else zin.read(n))
    with pytest.raises(FmuFileError, match="cannot load its binary"):
        open_fmu(p, parameters=START)


def test_missing_variable_names_it_and_the_fix(tmp_path, fmu2):
    p = rewrite(fmu2, tmp_path / "car.fmu", xml=lambda s: s.replace('name="mu"', 'name="road_friction"'))
    with pytest.raises(FmuInterfaceError) as e:
        open_fmu(p, parameters=START)
    msg = str(e.value)
    assert "has no variable 'mu'" in msg and "[vehicle.variables] mu =" in msg
    # mapped, the same FMU works (the binary does not care about names)
    with open_fmu(p, variables={"mu": "road_friction"}, parameters=START) as car:
        assert car.step(1.0, 0.0, 0.7, 0.1).v > 0
        assert car.interface.fmu_names["mu"] == "road_friction"


def test_mapped_name_missing(fmu2):
    with pytest.raises(FmuInterfaceError, match="has no variable 'speed' \\(our 'v'\\)"):
        open_fmu(fmu2, variables={"v": "speed"}, parameters=START)


def test_wrong_type(tmp_path, fmu2):
    def x_as_integer(s: str) -> str:
        i = s.index('name="x"')
        j = s.index("<Real", i)
        return s[:j] + "<Integer" + s[j + len("<Real"):]

    p = rewrite(fmu2, tmp_path / "car.fmu", xml=x_as_integer)
    with pytest.raises(FmuInterfaceError, match="variable 'x' is of type Integer, must be Real"):
        open_fmu(p, parameters=START)


def test_wrong_causality(tmp_path, fmu3):
    p = rewrite(fmu3, tmp_path / "car.fmu",
                xml=lambda s: s.replace('name="energy" valueReference="10" causality="output"',
                                        'name="energy" valueReference="10" causality="local"'))
    with pytest.raises(FmuInterfaceError, match="variable 'energy' has causality 'local', must be 'output'"):
        open_fmu(p, parameters=START)


def test_all_problems_reported_at_once(fmu2):
    with pytest.raises(FmuInterfaceError) as e:
        open_fmu(fmu2, variables={"x": "px", "y": "py", "energy": ""}, parameters=START)
    msg = str(e.value)
    assert "'px'" in msg and "'py'" in msg and "energy (energy left in the battery) is required" in msg


def test_optional_variables_may_be_absent(fmu2):
    with open_fmu(fmu2, variables={"power": "", "a": "", "L": ""}, parameters={**START, "L": 99.0}) as car:
        s = car.step(2.0, 0.0, 0.7, 0.1)
        assert s.power_W == 0.0 and s.a == 0.0 and s.v > 0  # not read
        assert car.interface.parameter_vrs["L"] is None      # and L=99 not set (the FMU keeps 2.2)


def test_unknown_map_key_and_unknown_fmu_parameter(fmu2):
    with pytest.raises(FmuInterfaceError, match="unknown name.*'speed'"):
        open_fmu(fmu2, variables={"speed": "v"}, parameters=START)
    with pytest.raises(FmuInterfaceError, match=r"\[vehicle.parameters\] names 'turbo'"):
        open_fmu(fmu2, parameters=START, fmu_parameters={"turbo": 1.0})
    with pytest.raises(FmuInterfaceError, match=r"\[vehicle.parameters\] 'x' is not a real parameter"):
        open_fmu(fmu2, parameters=START, fmu_parameters={"x": 1.0})


def test_bad_parameter_fails_initialisation_with_the_fmu_log(fmu2):
    with pytest.raises(FmuCallError) as e:
        open_fmu(fmu2, parameters={**START, "L": -1.0})
    assert "invalid parameter: L (wheelbase) must be > 0" in str(e.value)


@pytest.mark.parametrize("which", [2, 3])
def test_do_step_failure_carries_the_fmu_log(fmu2, fmu3, which):
    car = open_fmu(fmu2 if which == 2 else fmu3, parameters=START)
    car.step(1.0, 0.0, 0.7, 0.1)
    with pytest.raises(FmuCallError) as e:
        car.step(1.0, 0.0, 0.0, 0.1)
    msg = str(e.value)
    assert "doStep(dt=0.1 s) returned Error at t=0.1 s" in msg
    assert "input mu must be in (0, 2]" in msg and "got 0" in msg
    with pytest.raises(FmuCallError, match="not a finite number"):
        car.reset()
        car.step(float("nan"), 0.0, 0.7, 0.1)
    car.close()
    car.close()  # idempotent
    with pytest.raises(VehicleFmuError, match="after close"):
        car.step(1.0, 0.0, 0.7, 0.1)


def test_errors_are_cosim_errors_with_exit_code(fmu2, tmp_path):
    cfg = VehicleConfig(fmu=str(tmp_path / "missing.fmu"))
    with pytest.raises(CosimError) as e:
        open_vehicle(cfg, 0.0, 0.0, 0.0, scenario_dir=None)
    assert e.value.exit_code == 2


def test_scenario_relative_fmu_path(fmu2, tmp_path):
    (tmp_path / "cars").mkdir()
    rewrite(fmu2, tmp_path / "cars" / "mine.fmu")
    cfg = VehicleConfig(fmu="cars/mine.fmu")
    with open_vehicle(cfg, 1.0, 2.0, 0.0, scenario_dir=tmp_path) as car:
        assert car.state.x == 1.0


@pytest.mark.parametrize("which", [2, 3])
def test_instantiate_failure_carries_the_fmu_log(tmp_path, fmu2, fmu3, which):
    # a modelDescription that does not belong to the binary (another GUID / instantiation token)
    p = rewrite(fmu2 if which == 2 else fmu3, tmp_path / "car.fmu",
                xml=lambda s: s.replace("{5b0c7e2a-", "{6b0c7e2a-"))
    with pytest.raises(FmuCallError) as e:
        open_fmu(p, parameters=START)
    assert "does not match this binary" in str(e.value)


def test_check_vehicle_without_running(tmp_path, fmu2, monkeypatch):
    from cosim import paths
    from cosim.scenario import load_scenario
    from cosim.vehicle import check_vehicle

    scenario = Path(__file__).resolve().parent.parent / "scenarios" / "track_heavy_car.toml"
    sc = load_scenario(scenario)
    assert "interface ok" in check_vehicle(sc.vehicle, scenario.parent)
    monkeypatch.setattr(paths, "FMU_BUILD_DIR", tmp_path / "empty")  # nothing built: checks the XML source
    heavy = VehicleConfig(fmu="builtin:dynamic_bicycle", variables=sc.vehicle.variables)
    assert "interface ok; not built yet" in check_vehicle(heavy)
    assert "not built yet" in check_vehicle(VehicleConfig(fmu=str(tmp_path / "empty" / "vehicle-fmi3.fmu")))
    bad = VehicleConfig(fmu="builtin:dynamic_bicycle", variables={"x": "pos_x"})
    with pytest.raises(FmuInterfaceError, match="has no variable 'v_cmd'"):
        check_vehicle(bad)
    with pytest.raises(CosimError, match="unknown built-in vehicle model 'bus'"):
        check_vehicle(VehicleConfig(fmu="builtin:bus"))
    monkeypatch.undo()
    assert "interface ok" in check_vehicle(VehicleConfig(fmu=str(fmu2)))
    with pytest.raises(FmuFileError, match="no such file"):
        check_vehicle(VehicleConfig(fmu="nowhere.fmu"), scenario_dir=tmp_path)


def test_two_instances_are_independent_and_keep_their_own_logs(fmu2):
    a = open_fmu(fmu2, parameters=START, instance_name="a")
    b = open_fmu(fmu2, parameters={**START, "x0": 10.0}, instance_name="b")
    try:
        for _ in range(10):
            sa = a.step(2.0, 0.0, 0.7, 0.1)
            sb = b.step(4.0, 0.0, 0.7, 0.1)
        # 1 s from rest: a reaches 2 m/s (1.39 m), b keeps accelerating to 3.3 m/s (1.65 m), from x0 = 10
        assert sa.x == pytest.approx(2.0 - 2.0 ** 2 / (2 * 3.3))
        assert sb.x == pytest.approx(10.0 + 3.3 / 2)
        with pytest.raises(FmuCallError):
            b.step(1.0, 0.0, -1.0, 0.1)
        assert any("mu must be" in m for m in b.messages)
        assert not a.messages
        assert a.step(2.0, 0.0, 0.7, 0.1).x > sa.x  # a is unaffected by b's failure
    finally:
        a.close()
        b.close()
