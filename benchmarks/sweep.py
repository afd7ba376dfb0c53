"""A sweep against a shell loop: 20 runs of track_basic with different seeds.

    .venv/bin/python benchmarks/sweep.py [--runs N] [--workers W]

1. Warm-up (not timed): the stp of each seed is tuned once and cached under
   runs/.cache, so both ways below read it and neither pays the tuning.
2. Shell loop: N `cosim run` processes one after another (in-process
   transport, no plots or animation), as a user's `for` loop does.
3. Sweep: `cosim sweep` with seeds = N on a local cluster of W workers
   (one process, timed whole: cluster start, runs, tables, plots).
Prints both wall times, the speedup, and the sweep's overhead per run:
(W x sweep wall - the runs' own time inside the workers) / N, i.e. what the
engine, the tables and idle workers cost on top of the runs.
Goals: speedup >= 1.7 on 2 cores, overhead <= 0.5 s per run.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import tomli_w

ROOT = Path(__file__).resolve().parent.parent
SPEEDUP_GOAL = 1.7
OVERHEAD_GOAL_S = 0.5


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def _cosim(*args: str) -> None:
    subprocess.run([sys.executable, "-m", "cosim.cli", *args], cwd=ROOT, env=_env(), check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    base = tomllib.loads((ROOT / "scenarios" / "track_basic.toml").read_text())
    with tempfile.TemporaryDirectory(prefix="cosim-bench-sweep-") as tmp:
        tmp = Path(tmp)
        spec = tmp / "seeds.toml"
        spec.write_text(f'base = "track_basic"\nseeds = {a.runs}\n')
        print(f"warm-up: tuning stp for {a.runs} seeds (cached, not timed) ...", flush=True)
        _cosim("sweep", str(spec), "--out", str(tmp / "warm"), "--workers", str(a.workers), "--no-progress")

        files = []
        for seed in range(1, a.runs + 1):
            d = json.loads(json.dumps(base))
            d.setdefault("simulation", {})["seed"] = seed
            f = tmp / f"track_basic_seed{seed}.toml"
            f.write_text(tomli_w.dumps(d))
            files.append(f)
        t0 = time.perf_counter()
        for i, f in enumerate(files):
            _cosim("run", str(f), "--transport", "inprocess", "--no-plots", "--no-animation", "--no-progress",
                   "--out", str(tmp / "loop" / str(i)))
        loop_s = time.perf_counter() - t0

        t0 = time.perf_counter()
        start_unix = time.time()
        _cosim("sweep", str(spec), "--out", str(tmp / "sweep"), "--workers", str(a.workers), "--no-progress")
        sweep_s = time.perf_counter() - t0
        end_unix = time.time()
        records = [json.loads(p.read_text()) for p in (tmp / "sweep" / "runs").glob("*/sweep_run.json")]
        done = sum(1 for r in records if r["status"] == "done")
        in_worker_s = sum(r["task_wall_s"] for r in records)
        overhead = (a.workers * sweep_s - in_worker_s) / a.runs
        speedup = loop_s / sweep_s
        print(f"{a.runs} runs of track_basic (seeds 1..{a.runs}), {os.cpu_count()} cores")
        print(f"shell loop of `cosim run`: {loop_s:7.1f} s  ({loop_s / a.runs:.2f} s per run)")
        print(f"cosim sweep, {a.workers} workers: {sweep_s:7.1f} s  ({done}/{a.runs} done; "
              f"a run takes {in_worker_s / max(1, len(records)):.2f} s inside a worker)")
        first = min(r["started_unix_s"] for r in records)
        last = max(r["ended_unix_s"] for r in records)
        print(f"  of which: {first - start_unix:.1f} s before the first run starts (command, cluster, workers' "
              f"imports), {end_unix - last:.1f} s after the last run (tables, plots, cluster stop)")
        print(f"speedup {speedup:.2f}x (goal >= {SPEEDUP_GOAL}x): {'met' if speedup >= SPEEDUP_GOAL else 'NOT met'}")
        print(f"sweep overhead per run {overhead:.2f} s (goal <= {OVERHEAD_GOAL_S} s): "
              f"{'met' if overhead <= OVERHEAD_GOAL_S else 'NOT met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
