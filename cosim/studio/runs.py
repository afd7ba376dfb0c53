"""Runs from the studio: start ``cosim run --live`` as a child process, list run folders, read a finished run
for replay, and attach a viewer to a live run's bus (with that run's secret).

A run started here is the CLI's own command in its own process (SUMO is one per process), so it is the same
run as one started in a terminal; the studio attaches to it exactly as it attaches to one started by hand.
It runs without the animation (that takes long) but keeps its traffic frames (--keep-traffic), so that its
replay shows the other vehicles, the persons and the lights' colours.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cosim.bus.auth import SECRET_FILE_NAME, read_secret_file
from cosim.bus.live import LIVE_FILE_NAME, LiveBus
from cosim.errors import CosimError
from cosim.studio.confine import DataRoots, PathRefused, check_name

#: how long to wait for a started run to open its live bus (planning and stp tuning come first)
LIVE_WAIT_S = 120.0
#: a run started here holds its first tick until the studio's viewer is attached, at most this long
VIEWER_WAIT_S = 30.0
#: replay columns of log.csv the browser draws
REPLAY_COLUMNS = ("tick", "time_s", "x_m", "y_m", "theta_rad", "v_mps", "energy_J", "est_x_m", "est_y_m",
                  "est_theta_rad", "cov_xx", "cov_yy", "v_cmd_mps", "reason", "collisions", "front_light", "event",
                  "front_code", "done")


@dataclass
class StartedRun:
    rel: str
    out_dir: Path
    process: subprocess.Popen
    log_path: Path


@dataclass
class RunManager:
    roots: DataRoots
    started: dict[str, StartedRun] = field(default_factory=dict)

    def start(self, scenario_rel: str, transport: str, real_time: bool = False) -> dict[str, Any]:
        """``cosim run SCENARIO --live --transport T --out runs/NAME-studio-TIME`` as a child process."""
        if transport not in ("inprocess", "zenoh"):
            raise CosimError(f"transport {transport!r}: use inprocess or zenoh")
        scenario = self.roots.resolve(scenario_rel)
        if not scenario.is_file():
            raise PathRefused(f"scenario {scenario_rel!r}: no such file (save it first)")
        name = check_name(scenario.stem, "scenario name")
        stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y%m%dT%H%M%SZ")
        runs = self.roots.folder("runs")
        runs.mkdir(parents=True, exist_ok=True)
        out, n = runs / f"{name}-studio-{stamp}", 2
        while out.exists():
            out, n = runs / f"{name}-studio-{stamp}-{n}", n + 1
        out.mkdir()
        log_path = out.parent / f".{out.name}.studio.log"
        cmd = [sys.executable, "-m", "cosim.cli", "run", str(scenario), "--live", "--live-wait", str(VIEWER_WAIT_S),
               "--transport", transport,
               "--out", str(out), "--no-animation", "--keep-traffic", "--no-progress"]
        cmd += ["--real-time"] if real_time else []
        with open(log_path, "w") as log:
            proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        rel = self.roots.relative(out)
        self.started[rel] = StartedRun(rel, out, proc, log_path)
        return {"run": rel, "pid": proc.pid}

    def status(self, rel: str) -> dict[str, Any]:
        """A started run's state: live (bus up), running, or finished with its exit code and last lines."""
        out = self.roots.resolve(rel)
        run = self.started.get(rel)
        st: dict[str, Any] = {"run": rel, "live": (out / LIVE_FILE_NAME).is_file(),
                              "finished": (out / "summary.json").is_file(), "map": None}
        if (out / "scenario.toml").is_file():
            import tomllib
            st["map"] = _map_of_run(self.roots, tomllib.loads((out / "scenario.toml").read_text()))
        if run is not None:
            code = run.process.poll()
            st["exit_code"] = code
            if code is not None:
                st["output"] = run.log_path.read_text()[-3000:] if run.log_path.is_file() else ""
        return st

    def stop_all(self) -> None:
        for run in self.started.values():
            if run.process.poll() is None:
                run.process.terminate()
        for run in self.started.values():
            try:
                run.process.wait(10)
            except subprocess.TimeoutExpired:
                run.process.kill()


def list_runs(roots: DataRoots) -> list[dict[str, Any]]:
    base = roots.folder("runs")
    if not base.is_dir():
        return []
    out = []
    for d in sorted((p for p in base.iterdir() if p.is_dir() and not p.name.startswith(".")),
                    key=lambda p: p.stat().st_mtime, reverse=True):
        live, done = (d / LIVE_FILE_NAME).is_file(), (d / "summary.json").is_file()
        if live or done or (d / "log.csv").is_file():
            out.append({"run": roots.relative(d), "name": d.name, "live": live, "finished": done})
    return out


def live_target(roots: DataRoots, rel: str) -> tuple[LiveBus, bytes]:
    """The live bus of a run folder and its secret (the run's bus.secret); a clear error when it has none."""
    out = roots.resolve(rel)
    if not (out / LIVE_FILE_NAME).is_file():
        raise CosimError(f"run {rel}: no live bus (it was not started with `cosim run --live`, or it is over)")
    return LiveBus.read(out), read_secret_file(out / SECRET_FILE_NAME)


def _num(v: Any) -> Any:
    if isinstance(v, float):
        return round(v, 4) if math.isfinite(v) else None
    return v


def replay(roots: DataRoots, rel: str) -> dict[str, Any]:
    """A run folder as the replay view needs it: the log's columns, the paths, the traffic, the summary."""
    from cosim.report.run_files import read_light_states, read_paths, read_traffic
    from cosim.report.runlog import read_log

    out = roots.resolve(rel)
    if not (out / "log.csv").is_file():
        raise PathRefused(f"run {rel!r}: no log.csv (not a run folder)")
    log = read_log(out / "log.csv")
    cols = {}
    for c in REPLAY_COLUMNS:
        if c in log:
            a = log[c]
            cols[c] = [_num(x) for x in (a.tolist() if isinstance(a, np.ndarray) else list(a))]
    traffic = read_traffic(out)
    frames = {str(t): {"vehicles": np.round(v, 2).tolist(), "persons": np.round(p, 2).tolist()}
              for t, (v, p) in traffic.items() if len(v) or len(p)}
    # the lights' colours where they change (the replay holds each until the next): the log does not keep them
    lights, shown = {}, None
    for t, states in sorted(read_light_states(out).items()):
        if states != shown:
            lights[str(t)] = {str(z): c for z, c in states.items()}
            shown = states
    summary = json.loads((out / "summary.json").read_text()) if (out / "summary.json").is_file() else {}
    scen = (out / "scenario.toml").read_text() if (out / "scenario.toml").is_file() else ""
    import tomllib
    sc = tomllib.loads(scen) if scen else {}
    map_dir = _map_of_run(roots, sc)
    return {"run": rel, "log": cols, "paths": [{"tick": t, "xy": np.round(xy[::10], 2).tolist()}
                                               for t, xy in read_paths(out)],
            "traffic": frames, "lights": lights, "summary": {k: _num(v) for k, v in summary.items() if not isinstance(v, (dict, list))},
            "map": map_dir, "vehicle": sc.get("vehicle", {})}


def _map_of_run(roots: DataRoots, sc: dict[str, Any]) -> str | None:
    """The request path of a run's map (its scenario.toml keeps the map as a name or an absolute path)."""
    m = sc.get("map")
    if not m:
        return None
    p = Path(m)
    cands = [p] if p.is_absolute() else [roots.folder("maps") / m]
    for c in cands:
        try:
            if (c / "grid.json").is_file():
                return roots.relative(c)
        except PathRefused:
            return None
    return None


def wait_for(predicate, timeout_s: float, every_s: float = 0.1) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(every_s)
    return False
