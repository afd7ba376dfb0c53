"""A run kept whole: its folder locked, SIGTERM handled like Ctrl-C, every node watched every tick, ports chosen
again when another run took them, unpacked FMUs cleaned up (real processes, real signals)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from cosim.bus.zenoh_session import free_loopback_endpoint
from cosim.errors import NodeError
from cosim.report.runlog import read_log
from cosim.vehicle.fmu import UNZIP_PREFIX, sweep_stale_unzip_dirs
from tests.test_master_loop import ROOT, _descendants_of, scenario_copy


def _cosim(*args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "cosim.cli", *args], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _wait_for_rows(proc: subprocess.Popen, out: Path, timeout_s: float = 90.0) -> None:
    """Until the run's log has its first flush (50 ticks): the loop is running."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if (out / "log.csv").is_file() and (out / "log.csv").read_text().count("\n") > 1:
            return
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.1)
    pytest.fail("the run did not start")


def _fmu_dirs_of(pid: int) -> list[Path]:
    return list(Path(tempfile.gettempdir()).glob(f"{UNZIP_PREFIX}{pid}-*"))


@pytest.mark.parametrize("transport", ["inprocess", "zenoh"])
def test_sigterm_writes_the_summary_and_paths_exits_143_and_cleans_up(tmp_path, transport):
    scn = scenario_copy(tmp_path, "track_basic", transport={"endpoint": free_loopback_endpoint()})
    out = tmp_path / "run"
    proc = _cosim("run", str(scn), "--transport", transport, "--out", str(out), "--real-time", "--no-plots",
                  "--no-animation", "--no-progress")
    try:
        _wait_for_rows(proc, out)
        assert _fmu_dirs_of(proc.pid)  # the FMU is unpacked while the run goes
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 143, err
    assert "interrupted (SIGTERM)" in err and "Ctrl-C" not in err
    s = json.loads((out / "summary.json").read_text())
    assert s["end_reason"] == "interrupted" and s["error"] == "interrupted (SIGTERM)"
    assert (out / "plan_paths.csv").is_file() and len(read_log(out / "log.csv")["tick"]) >= 50
    assert not _fmu_dirs_of(proc.pid)
    assert not (out / "bus.secret").exists()


def test_stale_unpacked_fmus_of_dead_processes_are_swept(tmp_path):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True).stdout.strip()
    stale = tmp_path / f"{UNZIP_PREFIX}{dead}-abc123"
    live = tmp_path / f"{UNZIP_PREFIX}{os.getpid()}-def456"
    other = tmp_path / "cosim-fmu-notes"
    for d in (stale, live, other):
        (d / "binaries").mkdir(parents=True)
    assert sweep_stale_unzip_dirs(str(tmp_path)) == [str(stale)]
    assert not stale.exists() and live.exists() and other.exists()  # a recent folder of the old kind stays


def test_a_second_run_with_the_same_out_is_refused_while_the_first_goes_on(tmp_path):
    scn = scenario_copy(tmp_path, "track_basic")
    out = tmp_path / "run"
    first = _cosim("run", str(scn), "--transport", "inprocess", "--out", str(out), "--real-time", "--no-plots",
                   "--no-animation", "--no-progress")
    try:
        _wait_for_rows(first, out)
        second = subprocess.run([sys.executable, "-m", "cosim.cli", "run", str(scn), "--transport", "inprocess",
                                 "--out", str(out), "--no-plots", "--no-animation", "--no-progress"], cwd=ROOT,
                                capture_output=True, text=True, timeout=120)
        assert second.returncode == 2, second.stderr
        assert f"another run (pid {first.pid}) is writing there" in second.stderr
        assert "Traceback" not in second.stderr
        assert first.poll() is None  # the first run is untouched
        first.send_signal(signal.SIGINT)
        _, err = first.communicate(timeout=20)
    finally:
        if first.poll() is None:
            first.kill()
    assert first.returncode == 130 and "interrupted (Ctrl-C, SIGINT)" in err
    rows = read_log(out / "log.csv")
    assert list(rows["tick"]) == list(range(len(rows["tick"])))  # one run's rows, in order


def test_two_plain_runs_started_together_both_succeed(tmp_path):
    # the same endpoint for both, as two plain `cosim run` of one scenario would have
    scn = scenario_copy(tmp_path, "track_basic", transport={"endpoint": free_loopback_endpoint()},
                        simulation={"end_time_s": 3.0})
    runs = [_cosim("run", str(scn), "--out", str(tmp_path / f"run{i}"), "--no-plots", "--no-animation",
                   "--no-progress") for i in range(2)]
    results = [p.communicate(timeout=240) for p in runs]
    assert [p.returncode for p in runs] == [0, 0], results
    endpoints = {json.loads((tmp_path / f"run{i}" / "summary.json").read_text())["transport_detail"]["endpoint"]
                 for i in range(2)}
    assert len(endpoints) == 2
    assert not any("os error" in err or ".rs:" in err for _, err in results)


@pytest.mark.parametrize("started", ["child", "by hand"])
def test_a_killed_guidance_node_ends_the_run_with_exit_4(tmp_path, started):
    """Guidance is asked only at the start (and on a kidnap): its death must still end the run at once."""
    ep = free_loopback_endpoint()
    external = ["guidance"] if started == "by hand" else []
    scn = scenario_copy(tmp_path, "track_basic", transport={"endpoint": ep, "external_nodes": external})
    out = tmp_path / "run"
    hand = None
    if external:
        hand = subprocess.Popen([sys.executable, "-m", "cosim.cli", "node", "guidance", "--connect", ep,
                                 "--secret-file", str(tmp_path)], cwd=ROOT, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
    proc = _cosim("run", str(scn), "--transport", "zenoh", "--out", str(out), "--real-time", "--no-plots",
                  "--no-animation", "--no-progress")
    try:
        _wait_for_rows(proc, out)
        victim = hand.pid if hand else next(p for p, cmd in _descendants_of(proc.pid).items()
                                            if " node guidance " in cmd + " ")
        os.kill(victim, signal.SIGKILL)
        t0 = time.monotonic()
        _, err = proc.communicate(timeout=40)
        elapsed = time.monotonic() - t0
    finally:
        for p in (proc, hand):
            if p is not None and p.poll() is None:
                p.kill()
    assert proc.returncode == NodeError.exit_code, err
    # at once: guidance is not asked again in this run, so without the liveness watch the real-time run would go on
    # for its remaining ~60 s; the bound leaves a loaded 2-core machine time to close SUMO and write the summary
    assert "node guidance" in err and elapsed < 30.0
    s = json.loads((out / "summary.json").read_text())
    assert s["end_reason"] == "error" and "guidance" in s["error"]
