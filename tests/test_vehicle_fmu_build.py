"""The FMU build (reproducible, stale detection, missing compiler) and proper FMI behaviour of the built FMUs."""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from cosim import paths
from cosim.errors import MissingPartError
from cosim.vehicle import MODELS, build_fmu, ensure_fmu, open_fmu
from cosim.vehicle.build import file_sha256, fmu_path

ROOT = Path(__file__).resolve().parent.parent
ALL = [(m, v) for m in MODELS for v in (2, 3)]


@pytest.fixture(scope="session")
def built():
    return {(m, v): ensure_fmu(m, v) for m, v in ALL}


@pytest.mark.parametrize("model,version", ALL)
def test_fmpy_validate_passes(built, model, version):
    assert validate_fmu(str(built[model, version])) == []


@pytest.mark.parametrize("model,version", ALL)
def test_archive_layout(built, model, version):
    with zipfile.ZipFile(built[model, version]) as z:
        infos = z.infolist()
    names = [i.filename for i in infos]
    assert names == sorted(names)
    assert all(i.date_time == (1980, 1, 1, 0, 0, 0) for i in infos)
    folder = "linux64" if version == 2 else "x86_64-linux"
    sources = ["sources/config.h", f"sources/fmi{version}.c", "sources/instance.h", "sources/mathutil.h",
               "sources/model.c", "sources/model.h"]
    if version == 3:
        sources.insert(0, "sources/buildDescription.xml")
    if sys.platform.startswith("linux") and os.uname().machine == "x86_64":
        assert names == [f"binaries/{folder}/{model}.so", "modelDescription.xml", *sources]


def test_build_is_reproducible_and_detects_staleness(tmp_path, monkeypatch):
    monkeypatch.setattr(paths, "FMU_BUILD_DIR", tmp_path / "a")
    first = build_fmu("vehicle", 2)
    assert first.built and first.path.parent == tmp_path / "a"
    assert ensure_fmu("vehicle", 2) == first.path
    assert not build_fmu("vehicle", 2).built          # up to date
    os.utime(first.path, (1_000_000, 1_000_000))       # older than its sources -> stale
    assert build_fmu("vehicle", 2).built
    digest = file_sha256(first.path)
    monkeypatch.setattr(paths, "FMU_BUILD_DIR", tmp_path / "b")
    second = build_fmu("vehicle", 2, force=True)
    assert file_sha256(second.path) == digest
    # the same bytes from a checkout somewhere else (source paths do not leak into the binary)
    shutil.copytree(ROOT / "fmu", tmp_path / "elsewhere" / "fmu", ignore=shutil.ignore_patterns("build"))
    monkeypatch.setattr(paths, "FMU_DIR", tmp_path / "elsewhere" / "fmu")
    monkeypatch.setattr(paths, "FMU_BUILD_DIR", tmp_path / "elsewhere" / "fmu" / "build")
    assert file_sha256(build_fmu("vehicle", 2).path) == digest


def test_missing_compiler_is_a_clear_error(tmp_path, monkeypatch):
    monkeypatch.setattr(paths, "FMU_BUILD_DIR", tmp_path)
    monkeypatch.setenv("CC", "no-such-compiler-xyz")
    with pytest.raises(MissingPartError, match="no C compiler.*apt-get install gcc"):
        build_fmu("vehicle", 3)
    assert not fmu_path("vehicle", 3).exists()


def test_cli_build_fmu_exit_code_without_compiler(tmp_path):
    env = {**os.environ, "CC": "no-such-compiler-xyz", "COSIM_ROOT": str(tmp_path)}
    shutil.copytree(ROOT / "fmu", tmp_path / "fmu", ignore=shutil.ignore_patterns("build"))
    proc = subprocess.run([sys.executable, "-m", "cosim.cli", "build-fmu", "--fmi", "2"], env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 3
    assert "apt-get install gcc" in proc.stderr


def test_cli_build_fmu_builds(tmp_path):
    shutil.copytree(ROOT / "fmu", tmp_path / "fmu", ignore=shutil.ignore_patterns("build"))
    env = {**os.environ, "COSIM_ROOT": str(tmp_path)}
    proc = subprocess.run([sys.executable, "-m", "cosim.cli", "build-fmu", "--fmi", "3"], env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.count("built: ") == 3
    assert (tmp_path / "fmu" / "build" / "vehicle-fmi3.fmu").is_file()
    assert (tmp_path / "fmu" / "build" / "dynamic-bicycle-fmi3.fmu").is_file()
    assert (tmp_path / "fmu" / "build" / "vehicle-cg-fmi3.fmu").is_file()


# ---------------------------------------------------------------------------- FMI behaviour, through fmpy
def _slave(path, log):
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    md = read_model_description(str(path))
    d = extract(str(path))
    if md.fmiVersion.startswith("2"):
        from fmpy.fmi2 import defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

        fmu = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier)
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(lambda env, name, status, cat, msg: log.append(msg.decode()))
        cb.allocateMemory = defaultCallbacks.allocateMemory
        cb.freeMemory = defaultCallbacks.freeMemory
        fmu._cb = cb
        fmu.instantiate(callbacks=cb, loggingOn=True)
        fmu.setupExperiment(startTime=0.0)
    else:
        fmu = FMU3Slave(guid=md.instantiationToken, unzipDirectory=d,
                        modelIdentifier=md.coSimulation.modelIdentifier)
        fmu.instantiate(loggingOn=True, logMessage=lambda env, status, cat, msg: log.append(msg.decode()))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    return md, fmu, vr


def _set(fmu, vrs, values):
    return fmu.setReal(vrs, values) if hasattr(fmu, "setReal") else fmu.setFloat64(vrs, values)


def _get(fmu, vrs):
    return fmu.getReal(vrs) if hasattr(fmu, "getReal") else fmu.getFloat64(vrs)


def _init(fmu):
    if hasattr(fmu, "setupExperiment"):
        fmu.enterInitializationMode()
    else:
        fmu.enterInitializationMode(startTime=0.0)
    fmu.exitInitializationMode()


def _do_step(fmu, t, h):
    return fmu.doStep(t, h)


@pytest.mark.parametrize("model,version", ALL)
def test_start_values_match_the_model_description(built, model, version):
    """The C variable table and the hand-written modelDescription agree (names aside, by value reference)."""
    log: list[str] = []
    md, fmu, vr = _slave(built[model, version], log)
    fmu.enterInitializationMode() if version == 2 else fmu.enterInitializationMode(startTime=0.0)
    for v in md.modelVariables:
        if v.causality in ("parameter", "input"):
            assert _get(fmu, [v.valueReference])[0] == pytest.approx(float(v.start), rel=1e-15), v.name
    fmu.exitInitializationMode()
    fmu.terminate()
    fmu.freeInstance()


@pytest.mark.parametrize("version", [2, 3])
def test_fmi_modes_and_error_statuses(built, version):
    log: list[str] = []
    md, fmu, vr = _slave(built["vehicle", version], log)
    # doStep before initialisation: an error status, not a crash
    with pytest.raises(FMICallException):
        _do_step(fmu, 0.0, 0.1)
    assert any("must not be called in instantiated mode" in m for m in log)
    # parameters settable before initialisation
    _set(fmu, [vr["L"], vr["v0"], vr["energy0"]], [3.0, 2.0, 100.0])
    _init(fmu)
    # ... but not after
    with pytest.raises(FMICallException):
        _set(fmu, [vr["L"]], [1.0])
    assert any("parameter L can only be set before the end of initialization" in m for m in log)
    with pytest.raises(FMICallException):
        _set(fmu, [vr["x"]], [1.0])
    assert any("x is an output and cannot be set" in m for m in log)
    # wrong communication point
    with pytest.raises(FMICallException):
        _do_step(fmu, 5.0, 0.1)
    assert any("does not match the FMU time" in m for m in log)
    # steps work, L = 3 and v0 = 2 took effect, battery of 100 J runs out (an event message with logging on)
    _set(fmu, [vr["v_cmd"], vr["steer_rate_cmd"]], [2.0, 0.0])
    t = 0.0
    for _ in range(20):
        _do_step(fmu, t, 0.1)
        t += 0.1
    x, v, energy = _get(fmu, [vr["x"], vr["v"], vr["energy"]])
    assert energy == 0.0 and v == 0.0
    assert any("battery empty at t=" in m for m in log)
    # reset: back to the start values
    fmu.reset()
    _init(fmu)
    assert _get(fmu, [vr["x"], vr["energy"]]) == [0.0, 5e6]
    fmu.terminate()
    fmu.freeInstance()


@pytest.mark.parametrize("version", [2, 3])
def test_fmu_state_get_set_and_serialize(built, version):
    log: list[str] = []
    md, fmu, vr = _slave(built["vehicle", version], log)
    assert (md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate)
    _init(fmu)
    out = [vr[n] for n in ("x", "y", "theta", "phi", "v", "energy")]
    _set(fmu, [vr["v_cmd"], vr["steer_rate_cmd"]], [4.0, 0.5])
    t = 0.0
    for _ in range(10):
        _do_step(fmu, t, 0.1)
        t += 0.1
    get_state = fmu.getFMUstate if version == 2 else fmu.getFMUState
    set_state = fmu.setFMUstate if version == 2 else fmu.setFMUState
    serialize = fmu.serializeFMUstate if version == 2 else fmu.serializeFMUState
    deserialize = fmu.deSerializeFMUstate if version == 2 else fmu.deserializeFMUState
    state = get_state()
    blob = serialize(state)

    def ahead():
        tt = t
        for _ in range(10):
            _do_step(fmu, tt, 0.1)
            tt += 0.1
        return _get(fmu, out)

    first = ahead()
    set_state(state)
    assert ahead() == first
    restored = deserialize(blob) if version == 2 else deserialize(bytes(blob))
    set_state(restored)
    assert ahead() == first
    fmu.terminate()
    fmu.freeInstance()


def test_wrong_guid_refuses_to_instantiate(built):
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(built["vehicle", 2]))
    fmu = FMU2Slave(guid="{not-the-guid}", unzipDirectory=extract(str(built["vehicle", 2])),
                    modelIdentifier="vehicle")
    with pytest.raises(Exception, match="instantiate"):
        fmu.instantiate()
    fmu.freeLibrary()


def test_adapter_captures_event_log_when_logging_on(built):
    with open_fmu(built["vehicle", 2], parameters={"x0": 0, "y0": 0, "theta0": 0, "energy0": 500.0},
                  logging_on=True) as car:
        for _ in range(10):
            car.step(1.0, 0.0, 0.7, 0.1)
        # 0 -> 1 m/s: 810 * 3.3 * 3.3 t^2 / 2 + 1000 t = 500 J at t = 0.2419 s
        assert any("battery empty at t=0.2419 s" in m for m in car.messages)
    with open_fmu(built["vehicle", 3], parameters={"x0": 0, "y0": 0, "theta0": 0, "energy0": 500.0}) as car:
        for _ in range(10):
            car.step(1.0, 0.0, 0.7, 0.1)
        assert not car.messages  # events only when asked for


def test_relocate_keeps_energy_and_clock(built):
    with open_fmu(built["vehicle", 2], parameters={"x0": 0, "y0": 0, "theta0": 0}) as car:
        for _ in range(20):
            car.step(3.0, 0.0, 0.7, 0.1)
        e = car.state.energy_J
        s = car.relocate(50.0, -20.0, 1.0)
        assert (s.x, s.y, s.theta, s.v, s.energy_J) == (50.0, -20.0, 1.0, 0.0, e)
        assert car.time_s == pytest.approx(2.0)
        s = car.step(3.0, 0.0, 0.7, 0.1)
        assert s.energy_J < e and car.time_s == pytest.approx(2.1)


def test_simulate_fmu_runs_them(built):
    from fmpy import simulate_fmu

    for (model, version), path in built.items():
        r = simulate_fmu(str(path), stop_time=1.0, step_size=0.1, output_interval=0.1)
        assert len(r) == 11 and r["time"][-1] == pytest.approx(1.0)


def test_ctypes_exports_only_the_fmi_api(built):
    if not sys.platform.startswith("linux"):
        pytest.skip("nm layout is Linux-specific")
    from fmpy import extract

    d = extract(str(built["vehicle", 2]))
    lib = next(Path(d, "binaries").rglob("*.so"))
    out = subprocess.run(["nm", "-D", "--defined-only", str(lib)], capture_output=True, text=True).stdout
    exported = {line.split()[-1] for line in out.splitlines() if " T " in line}
    assert all(name.startswith("fmi2") for name in exported) and "fmi2DoStep" in exported
    assert len(exported) == 34
    ctypes.CDLL(str(lib))  # loads on its own


def test_build_refuses_an_invalid_model_description(tmp_path, monkeypatch):
    shutil.copytree(ROOT / "fmu", tmp_path / "fmu", ignore=shutil.ignore_patterns("build"))
    xml = tmp_path / "fmu" / "vehicle" / "FMI2.xml"
    xml.write_text(xml.read_text().replace('name="x0"', 'name="x"'))  # two variables named x
    monkeypatch.setattr(paths, "FMU_DIR", tmp_path / "fmu")
    monkeypatch.setattr(paths, "FMU_BUILD_DIR", tmp_path / "fmu" / "build")
    from cosim.vehicle.build import FmuBuildError

    with pytest.raises(FmuBuildError, match="does not validate.*FMI2.xml"):
        build_fmu("vehicle", 2)
    assert not (tmp_path / "fmu" / "build" / "vehicle-fmi2.fmu").exists()


def test_compiler_errors_are_reported(tmp_path, monkeypatch):
    shutil.copytree(ROOT / "fmu", tmp_path / "fmu", ignore=shutil.ignore_patterns("build"))
    src = tmp_path / "fmu" / "vehicle" / "model.c"
    src.write_text(src.read_text() + "\nthis is not C;\n")
    monkeypatch.setattr(paths, "FMU_DIR", tmp_path / "fmu")
    monkeypatch.setattr(paths, "FMU_BUILD_DIR", tmp_path / "fmu" / "build")
    from cosim.vehicle.build import FmuBuildError

    with pytest.raises(FmuBuildError, match="(?s)building the vehicle FMU \\(FMI 3\\) failed.*model.c:.*error"):
        build_fmu("vehicle", 3)


@pytest.mark.parametrize("version", [2, 3])
def test_source_fmu_compiles_with_fmpy_and_drives_the_same(built, tmp_path, version):
    """The FMUs carry their sources: another tool (here fmpy's CMake build) can make the binary."""
    if shutil.which("cmake") is None:
        pytest.skip("cmake not installed: fmpy's source build needs it")
    from fmpy.build import build_platform_binary

    unzip = tmp_path / "unzipped"
    with zipfile.ZipFile(built["vehicle", version]) as z:
        z.extractall(unzip)
    shutil.rmtree(unzip / "binaries")
    build_platform_binary(unzip)
    rebuilt = tmp_path / "rebuilt.fmu"
    with zipfile.ZipFile(rebuilt, "w") as z:
        for f in sorted(unzip.rglob("*")):
            if f.is_file():
                z.write(f, f.relative_to(unzip).as_posix())

    def drive(path):
        with open_fmu(path, parameters={"x0": 1.0, "y0": 2.0, "theta0": 0.3}) as car:
            for k in range(100):
                s = car.step(4.0, 0.8 if (k // 10) % 2 else -0.6, 0.7, 0.1)
        return s

    a, b = drive(built["vehicle", version]), drive(rebuilt)
    assert (b.x, b.y, b.theta, b.energy_J) == pytest.approx((a.x, a.y, a.theta, a.energy_J), abs=1e-9)
