"""Microseconds per tick (set inputs + doStep + get outputs) of the vehicle FMUs, four ways, in one process.

    .venv/bin/python benchmarks/fmu_step.py [--ticks N] [--repeat R]

Rows, for the FMI 2 and the FMI 3 builds of fmu/vehicle (the simple car) and fmu/dynamic_bicycle
(the heavy car, RK4 at 2 ms inside; its variables mapped as in scenarios/track_heavy_car.toml):
  C loop           the FMU's own functions called from a small C program (no Python): the floor
  cosim adapter    VehicleFMU.step (from open_fmu): ctypes prototypes bound once, pre-allocated arrays
  fmpy slave API   FMU2Slave/FMU3Slave setReal/doStep/getReal (lists in, lists out) per tick
  fmpy simulate    fmpy.simulate_fmu over the same number of steps (with constant input signals)
The ratio column is against the cosim adapter. Best of R repeats.
"""

from __future__ import annotations

import argparse
import ctypes
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from cosim.scenario import load_scenario  # noqa: E402
from cosim.vehicle import ensure_fmu, open_fmu  # noqa: E402
from cosim.vehicle.build import find_compiler, fmi_headers_dir  # noqa: E402

DT = 0.1
#: the steering rate alternates +RATE / -RATE every tick, so the steering angle always moves
#: (the model's costlier case: sub-stepped heading integration) and never reaches its limit
RATE = 0.5
V_CMD = 3.0
INPUTS = ("v_cmd", "steer_rate_cmd", "mu")
OUTPUTS = ("x", "y", "theta", "phi", "v", "a", "energy", "power")

C_HARNESS = r"""
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "fmi%(v)sFunctions.h"
#define RATE %(rate)s
#if %(v)s == 2
static void logger2(void *env, const char *n, fmi2Status s, const char *c, const char *m, ...) { (void)env; (void)n; (void)s; (void)c; (void)m; }
#else
static void logger3(void *env, fmi3Status s, const char *c, const char *m) { (void)env; (void)s; (void)c; (void)m; }
#endif
int main(int argc, char **argv) {
    long ticks = atol(argv[2]);
    void *h = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!h) { fprintf(stderr, "%%s\n", dlerror()); return 1; }
    /* both models number their 3 inputs 1..3 and their 8 DESIGN outputs 4..11 */
    unsigned int in_vr[3] = {1, 2, 3}, out_vr[8] = {4, 5, 6, 7, 8, 9, 10, 11};
    double in[3] = {3.0, RATE, 0.7}, out[8];
    struct timespec t0, t1;
#if %(v)s == 2
    fmi2CallbackFunctions cb = {logger2, calloc, free, NULL, NULL};
    fmi2InstantiateTYPE *inst = (fmi2InstantiateTYPE *)dlsym(h, "fmi2Instantiate");
    fmi2SetRealTYPE *set = (fmi2SetRealTYPE *)dlsym(h, "fmi2SetReal");
    fmi2GetRealTYPE *get = (fmi2GetRealTYPE *)dlsym(h, "fmi2GetReal");
    fmi2DoStepTYPE *step = (fmi2DoStepTYPE *)dlsym(h, "fmi2DoStep");
    fmi2Component c = inst("bench", fmi2CoSimulation, argv[3], "", &cb, 0, 0);
    ((fmi2SetupExperimentTYPE *)dlsym(h, "fmi2SetupExperiment"))(c, 0, 0, 0, 0, 0);
    ((fmi2EnterInitializationModeTYPE *)dlsym(h, "fmi2EnterInitializationMode"))(c);
    ((fmi2ExitInitializationModeTYPE *)dlsym(h, "fmi2ExitInitializationMode"))(c);
    double t = 0.0;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (long k = 0; k < ticks; k++) {
        in[1] = (k & 1) ? -RATE : RATE;
        if (set(c, in_vr, 3, in) || step(c, t, %(dt)s, 1) || get(c, out_vr, 8, out)) return 2;
        t += %(dt)s;
    }
#else
    fmi3InstantiateCoSimulationTYPE *inst = (fmi3InstantiateCoSimulationTYPE *)dlsym(h, "fmi3InstantiateCoSimulation");
    fmi3SetFloat64TYPE *set = (fmi3SetFloat64TYPE *)dlsym(h, "fmi3SetFloat64");
    fmi3GetFloat64TYPE *get = (fmi3GetFloat64TYPE *)dlsym(h, "fmi3GetFloat64");
    fmi3DoStepTYPE *step = (fmi3DoStepTYPE *)dlsym(h, "fmi3DoStep");
    fmi3Instance c = inst("bench", argv[3], "", 0, 0, 0, 0, NULL, 0, NULL, logger3, NULL);
    ((fmi3EnterInitializationModeTYPE *)dlsym(h, "fmi3EnterInitializationMode"))(c, 0, 0, 0, 0, 0);
    ((fmi3ExitInitializationModeTYPE *)dlsym(h, "fmi3ExitInitializationMode"))(c);
    double t = 0.0, last;
    fmi3Boolean ev, term, early;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (long k = 0; k < ticks; k++) {
        in[1] = (k & 1) ? -RATE : RATE;
        if (set(c, in_vr, 3, in, 3) || step(c, t, %(dt)s, 1, &ev, &term, &early, &last) || get(c, out_vr, 8, out, 8))
            return 2;
        t += %(dt)s;
    }
#endif
    clock_gettime(CLOCK_MONOTONIC, &t1);
    printf("%%.6f %%.3f\n", ((t1.tv_sec - t0.tv_sec) + 1e-9 * (t1.tv_nsec - t0.tv_nsec)) / ticks * 1e6, out[0]);
    return 0;
}
"""


def c_loop_us(fmu_path: Path, version: int, ticks: int, workdir: Path) -> float:
    """Per-tick time of the FMU called from C (extracts the binary, compiles a tiny harness)."""
    import zipfile

    from fmpy import read_model_description

    md = read_model_description(str(fmu_path))
    token = md.guid if version == 2 else md.instantiationToken
    with zipfile.ZipFile(fmu_path) as z:
        lib_name = next(n for n in z.namelist() if n.startswith("binaries/"))
        lib = workdir / f"v{version}_{Path(lib_name).name}"
        lib.write_bytes(z.read(lib_name))
    src = workdir / f"harness{version}.c"
    src.write_text(C_HARNESS % {"v": version, "dt": repr(DT), "rate": repr(RATE)})
    exe = workdir / f"harness{version}"
    subprocess.run([find_compiler(), "-O2", "-std=c99", "-D_POSIX_C_SOURCE=199309L", f"-I{fmi_headers_dir()}",
                    str(src), "-o", str(exe), "-ldl"], check=True)
    out = subprocess.run([str(exe), str(lib), str(ticks), token], check=True, capture_output=True, text=True)
    return float(out.stdout.split()[0])


def adapter_us(fmu_path: Path, ticks: int, variables: dict[str, str]) -> float:
    with open_fmu(fmu_path, variables=variables, parameters={"x0": 0.0, "y0": 0.0, "theta0": 0.0}) as car:
        step = car.step
        t0 = time.perf_counter()
        for k in range(ticks):
            step(V_CMD, -RATE if k & 1 else RATE, 0.7, DT)
        return (time.perf_counter() - t0) / ticks * 1e6


def fmpy_slave_us(fmu_path: Path, version: int, ticks: int, variables: dict[str, str]) -> float:
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    md = read_model_description(str(fmu_path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    vin, vout = [vr[variables.get(n, n)] for n in INPUTS], [vr[variables.get(n, n)] for n in OUTPUTS]
    unzip = extract(str(fmu_path))
    ident = md.coSimulation.modelIdentifier
    if version == 2:
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=ident)
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        set_, get_ = fmu.setReal, fmu.getReal
    else:
        fmu = FMU3Slave(guid=md.instantiationToken, unzipDirectory=unzip, modelIdentifier=ident)
        fmu.instantiate()
        fmu.enterInitializationMode(startTime=0.0)
        fmu.exitInitializationMode()
        set_, get_ = fmu.setFloat64, fmu.getFloat64
    t = 0.0
    t0 = time.perf_counter()
    for k in range(ticks):
        set_(vin, [V_CMD, -RATE if k & 1 else RATE, 0.7])
        fmu.doStep(t, DT)
        get_(vout)
        t += DT
    elapsed = time.perf_counter() - t0
    fmu.terminate()
    fmu.freeInstance()
    return elapsed / ticks * 1e6


def simulate_us(fmu_path: Path, ticks: int, variables: dict[str, str]) -> float:
    from fmpy import simulate_fmu

    name = {n: variables.get(n, n) for n in INPUTS + OUTPUTS}
    k = np.arange(ticks + 1)
    signals = np.zeros(ticks + 1, dtype=[("time", float)] + [(name[n], float) for n in INPUTS])
    signals["time"] = k * DT
    signals[name["v_cmd"]] = V_CMD
    signals[name["steer_rate_cmd"]] = np.where(k & 1, -RATE, RATE)
    signals[name["mu"]] = 0.7
    t0 = time.perf_counter()
    result = simulate_fmu(str(fmu_path), stop_time=ticks * DT, step_size=DT, output_interval=DT,
                          input=signals, output=[name[n] for n in OUTPUTS])
    elapsed = time.perf_counter() - t0
    assert len(result) >= ticks, len(result)
    return elapsed / ticks * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    n, r = args.ticks, args.repeat
    heavy = dict(load_scenario(Path(__file__).resolve().parent.parent / "scenarios" / "track_heavy_car.toml")
                 .vehicle.variables)
    print(f"{n} ticks of {DT} s (set 3 inputs + doStep + get 8 outputs), steering rate "
          f"alternating +-{RATE} rad/s, best of {r}")
    print(f"{'model':<16} {'FMI':>3}  {'path':<16} {'us/tick':>9} {'x adapter':>10}")
    with tempfile.TemporaryDirectory() as tmp:
        for model, variables in (("vehicle", {}), ("dynamic_bicycle", heavy)):
            for version in (2, 3):
                path = ensure_fmu(model, version)
                rows = [
                    ("C loop", min(c_loop_us(path, version, n * 10, Path(tmp)) for _ in range(r))),
                    ("cosim adapter", min(adapter_us(path, n, variables) for _ in range(r))),
                    ("fmpy slave API", min(fmpy_slave_us(path, version, n, variables) for _ in range(r))),
                    ("fmpy simulate", min(simulate_us(path, n, variables) for _ in range(r))),
                ]
                base = rows[1][1]
                for name, us in rows:
                    print(f"{model:<16} {version:>3}  {name:<16} {us:>9.2f} {us / base:>10.2f}")


if __name__ == "__main__":
    main()
