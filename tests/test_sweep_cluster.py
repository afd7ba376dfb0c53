"""Sweeps on a real Dask cluster: its own scheduler and two workers started by its CLI on loopback.

The sweep's runs equal the same runs made one by one with `cosim run`; a
worker SIGKILLed mid-sweep loses no run; a failing run is recorded and the
others go on; a rerun skips what is done; a local cluster listens on loopback.
Runs are short (simulation.end_time_s) to keep the suite fast.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pytest
import tomli_w

ROOT = Path(__file__).resolve().parent.parent
DASK = Path(sys.executable).parent / "dask"
#: summary keys that hold wall-clock times, the real-time factor or per-node timings (differ run to run)
TIMING_KEYS = {"wall_time_s", "setup_wall_time_s", "real_time_factor", "node_step_time_s", "tick_breakdown",
               "tick_mean_us", "bus_run_id"}

pytestmark = pytest.mark.slow


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT)
    env.pop("DASK_SCHEDULER_ADDRESS", None)
    return env


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _cosim(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cosim.cli", *args], cwd=ROOT, env=_env(), capture_output=True,
                          text=True, timeout=timeout)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """`dask scheduler` + two `dask worker` processes (one thread each), all on 127.0.0.1.

    --dashboard-address 127.0.0.1:0: without a dashboard they still serve HTTP (health, metrics), by
    default on every interface."""
    if not DASK.exists():
        pytest.fail(f"{DASK} missing: pip install 'dask[distributed]' (pyproject.toml)")
    logs = tmp_path_factory.mktemp("dask")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = [subprocess.Popen([str(DASK), "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard",
                               "--dashboard-address", "127.0.0.1:0", "--no-show"], cwd=ROOT, env=_env(),
                              stdout=open(logs / "scheduler.log", "w"), stderr=subprocess.STDOUT)]
    from distributed import Client
    client = None
    try:
        for i in range(2):
            procs.append(subprocess.Popen([str(DASK), "worker", address, "--host", "127.0.0.1", "--nthreads", "1",
                                           "--no-nanny", "--no-dashboard", "--dashboard-address", "127.0.0.1:0",
                                           "--name", f"w{i}"], cwd=ROOT,
                                          env=_env(), stdout=open(logs / f"worker{i}.log", "w"),
                                          stderr=subprocess.STDOUT))
        client = Client(address, timeout="30s")
        client.wait_for_workers(2, timeout=60)
        yield address, client, procs
    finally:
        if client is not None:
            client.close()
        for p in procs:
            if p.poll() is None:
                p.terminate()
        for p in procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()


def _spec(tmp: Path, body: str) -> Path:
    f = tmp / "spec.toml"
    f.write_text(body)
    return f


def _summaries(sweep_dir: Path) -> dict[str, dict]:
    return {p.parent.name: json.loads(p.read_text()) for p in (sweep_dir / "runs").glob("*/summary.json")}


def _comparable(summary: dict) -> dict:
    out = {k: v for k, v in summary.items() if k not in TIMING_KEYS}
    out["plan"] = {k: v for k, v in summary["plan"].items() if k != "plan_time_s"}
    out["stp"] = summary["stp"]["stp"]  # how it was had (tuned, cache) and how long it took may differ
    return out


def test_sweep_on_the_cluster_equals_runs_made_one_by_one(cluster, tmp_path):
    address, _, _ = cluster
    spec = _spec(tmp_path, 'base = "track_basic"\nseeds = [1, 2]\n[set]\n"simulation.end_time_s" = 20.0\n')
    r = _cosim("sweep", str(spec), "--address", address, "--out", str(tmp_path / "sw"), "--no-progress")
    assert r.returncode == 0, r.stderr
    assert "2 run(s) done" in r.stdout
    info = json.loads((tmp_path / "sw" / "sweep.json").read_text())
    assert info["engine"]["scheduler"] == address and info["engine"]["local"] is False
    assert [s["status"] for s in info["runs"]] == ["done", "done"]
    swept = _summaries(tmp_path / "sw")
    assert len(swept) == 2
    base = tomllib.loads((ROOT / "scenarios" / "track_basic.toml").read_text())
    for seed in (1, 2):
        data = json.loads(json.dumps(base))
        data["simulation"].update(seed=seed, end_time_s=20.0)
        f = tmp_path / f"seed{seed}.toml"
        f.write_text(tomli_w.dumps(data))
        one = _cosim("run", str(f), "--transport", "inprocess", "--no-plots", "--no-animation", "--no-progress",
                     "--out", str(tmp_path / f"one{seed}"))
        assert one.returncode == 0, one.stderr
        alone = json.loads((tmp_path / f"one{seed}" / "summary.json").read_text())
        (name,) = [n for n in swept if n.endswith(f"seed{seed}")]
        assert swept[name]["run_id"] == alone["run_id"]
        assert _comparable(swept[name]) == _comparable(alone)
        assert (tmp_path / "sw" / "runs" / name / "log.csv").read_bytes() == \
            (tmp_path / f"one{seed}" / "log.csv").read_bytes()
    # the table: one row per run with the axis values and the summary's scalars
    import csv
    rows = list(csv.DictReader(open(tmp_path / "sw" / "sweep.csv")))
    assert [r["seed"] for r in rows] == ["1", "2"]
    assert {r["run_id"] for r in rows} == {s["run_id"] for s in swept.values()}
    assert all(r["status"] == "done" and float(r["distance_driven_m"]) > 10 for r in rows)
    import pyarrow.parquet as pq
    table = pq.read_table(tmp_path / "sw" / "sweep.parquet")
    assert table.num_rows == 2 and table.schema.field("distance_driven_m").type == "double"
    assert (tmp_path / "sw" / "plots" / "seeds.png").stat().st_size > 10_000
    cmp = _cosim("compare", str(tmp_path / "sw"), "--out", str(tmp_path / "cmp"))
    assert cmp.returncode == 0, cmp.stderr
    assert len(list(csv.reader(open(tmp_path / "cmp" / "compare.csv")))) == 3  # header + the 2 runs

    # a rerun skips both (same run ids), with no engine at all
    before = {p: p.stat().st_mtime_ns for p in (tmp_path / "sw" / "runs").glob("*/log.csv")}
    again = _cosim("sweep", str(spec), "--out", str(tmp_path / "sw"), "--no-progress")
    assert again.returncode == 0, again.stderr
    assert "0 run(s) done, 2 already done (skipped)" in again.stdout
    assert {p: p.stat().st_mtime_ns for p in (tmp_path / "sw" / "runs").glob("*/log.csv")} == before
    info2 = json.loads((tmp_path / "sw" / "sweep.json").read_text())
    assert [s["run_id"] for s in info2["runs"]] == [s["run_id"] for s in info["runs"]]
    assert all(s["skipped"] for s in info2["runs"])

    # a finished run whose id is not the one this run would get (another FMU, map or version) is run again
    rec_file = next((tmp_path / "sw" / "runs").glob("*seed1/sweep_run.json"))
    rec = json.loads(rec_file.read_text())
    rec_file.write_text(json.dumps({**rec, "run_id": "0000000000000000"}))
    third = _cosim("sweep", str(spec), "--out", str(tmp_path / "sw"), "--address", address, "--no-progress")
    assert third.returncode == 0, third.stderr
    assert "1 run(s) done, 1 already done (skipped)" in third.stdout


def test_a_failing_run_is_recorded_and_the_others_go_on(cluster, tmp_path):
    address, _, _ = cluster
    # the second route starts far off the track: planning fails for that run only
    spec = _spec(tmp_path, 'base = "track_basic"\nseeds = 1\n[set]\n"simulation.end_time_s" = 5.0\n'
                           '"controller.stp" = 0.05\n[axes]\n'
                           '"route.checkpoints" = [[[15.0, 60.0], [100.0, 235.0]], [[-900.0, -900.0], '
                           '[-800.0, -900.0]]]\n')
    r = _cosim("sweep", str(spec), "--address", address, "--out", str(tmp_path / "sw"), "--no-progress")
    assert r.returncode == 4, (r.stdout, r.stderr)
    assert "1 run(s) failed" in r.stderr and "rerun the same command" in r.stderr
    info = json.loads((tmp_path / "sw" / "sweep.json").read_text())
    assert [s["status"] for s in info["runs"]] == ["done", "failed"]
    assert info["runs"][1]["error"]
    assert info["counts"] == {"runs": 2, "done": 1, "failed": 1, "skipped": 0, "pending": 0}


def test_runs_over_zenoh_inside_the_workers(cluster, tmp_path):
    address, _, _ = cluster
    spec = _spec(tmp_path, 'base = "track_basic"\nseeds = [1, 2]\ntransport = "zenoh"\n[set]\n'
                           '"simulation.end_time_s" = 8.0\n"controller.stp" = 0.05\n'
                           '"events.wet_road" = [{start_time_s = 0.0, mu = 0.5}]\n')
    r = _cosim("sweep", str(spec), "--address", address, "--out", str(tmp_path / "sw"), "--no-progress")
    assert r.returncode == 0, (r.stdout, r.stderr)
    swept = _summaries(tmp_path / "sw")
    assert sorted(s["transport"] for s in swept.values()) == ["zenoh", "zenoh"]
    # each run its own loopback port: two workers starting runs at once never collide
    endpoints = {s["transport_detail"]["endpoint"] for s in swept.values()}
    assert len(endpoints) == 2 and all(e.startswith("tcp/127.0.0.1:") for e in endpoints)
    for name, s in swept.items():
        assert s["error"] is None and s["distance_driven_m"] > 5
        assert (tmp_path / "sw" / "runs" / name / "nodes").is_dir()
        ran = tomllib.loads((tmp_path / "sw" / "runs" / name / "scenario.toml").read_text())
        assert ran["events"]["wet_road"][0]["mu"] == 0.5  # a whole list set by its dotted name


def test_a_worker_killed_mid_sweep_loses_no_run(cluster, tmp_path):
    address, client, procs = cluster
    spec = _spec(tmp_path, 'base = "track_basic"\nseeds = [1, 2, 3]\n[set]\n"simulation.end_time_s" = 60.0\n'
                           '"controller.stp" = 0.05\n')
    sweep = subprocess.Popen([sys.executable, "-m", "cosim.cli", "sweep", str(spec), "--address", address,
                              "--out", str(tmp_path / "sw"), "--no-progress"], cwd=ROOT, env=_env(),
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    pids = client.run(os.getpid)
    killed = None
    deadline = time.monotonic() + 120
    while killed is None and time.monotonic() < deadline and sweep.poll() is None:
        for addr, keys in client.processing().items():
            names = [k.split("cosim-run-", 1)[1].rsplit("-", 1)[0] for k in keys if str(k).startswith("cosim-run-")]
            if names and (tmp_path / "sw" / "runs" / names[0] / "scenario.toml").is_file():
                killed = (names[0], pids[addr])
                os.kill(pids[addr], signal.SIGKILL)  # the run is under way: planned, set up or stepping
                break
        time.sleep(0.05)
    out, err = sweep.communicate(timeout=300)
    assert killed is not None, "no worker was seen holding a run"
    name, _ = killed
    info = json.loads((tmp_path / "sw" / "sweep.json").read_text())
    assert info["counts"]["pending"] == 0 and len(info["runs"]) == 3
    run = next(s for s in info["runs"] if s["name"] == name)
    if run["status"] == "done":  # retried on the other worker, into a fresh folder; the killed one kept
        assert run["attempts"] == 2, run
        assert run["earlier_attempts"] == [str(tmp_path / "sw" / "runs" / f"{name}.attempt-1")]
        assert (tmp_path / "sw" / "runs" / f"{name}.attempt-1" / "scenario.toml").is_file()
        assert not (tmp_path / "sw" / "runs" / f"{name}.attempt-1" / "summary.json").exists()
    else:
        assert run["status"] == "failed" and run["error"], run
    others = [s for s in info["runs"] if s["name"] != name]
    assert all(s["status"] == "done" and s["attempts"] == 1 for s in others), others
    assert sweep.returncode == (0 if run["status"] == "done" else 4), err
    # a replacement worker for the rest of the module
    procs.append(subprocess.Popen([str(DASK), "worker", address, "--host", "127.0.0.1", "--nthreads", "1",
                                   "--no-nanny", "--no-dashboard", "--dashboard-address", "127.0.0.1:0"],
                                  cwd=ROOT, env=_env(),
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
    client.wait_for_workers(2, timeout=60)


def test_the_local_cluster_listens_on_loopback_only():
    import psutil

    from cosim.sweep.engine import Engine

    with Engine(None, workers=2, n_runs=2) as engine:
        info = engine.info()
        assert info.local and info.workers == 2
        assert info.scheduler.startswith("tcp://127.0.0.1:")
        assert all(a.startswith("tcp://127.0.0.1:") for a in engine.client.scheduler_info()["workers"])
        me = psutil.Process()
        listening = []
        for p in [me] + me.children(recursive=True):
            listening += [c.laddr.ip for c in p.net_connections(kind="inet") if c.status == psutil.CONN_LISTEN]
        assert listening, "the cluster listens nowhere?"
        assert set(listening) == {"127.0.0.1"}, listening
