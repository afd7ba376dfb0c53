"""One run of a sweep, as it executes inside an engine worker process.

A worker process runs one run at a time (a lock, in case the worker was
started with several threads): libsumo is one SUMO per process, so runs never
share it. stp tuning stays in this process (no pool of its own under the
engine's). A run that raises is recorded with its error, not raised: the
sweep goes on. A folder left by an earlier attempt (a worker killed mid-run,
or a failed run being retried on a rerun) is moved aside to NAME.attempt-K,
so every attempt writes into a fresh folder and none is lost.
"""

from __future__ import annotations

import json
import os
import socket
import threading
import time
from pathlib import Path
from typing import Any

from cosim.scenario import scenario_from_dict
from cosim.sweep.results import RECORD_FILE

#: one run at a time in a process (libsumo is process-wide)
_RUN_LOCK = threading.Lock()
#: what a worker process imports when it starts (engine.py preloads it): a run's first task then
#: does not pay for importing SUMO, the FMU stack and the compiled kernels
RUN_MODULES = ("cosim.master",)


def move_aside(folder: Path) -> Path | None:
    """Rename an existing folder to NAME.attempt-K (the first free K); None when there was none."""
    if not folder.exists():
        return None
    k = 1
    while (target := folder.with_name(f"{folder.name}.attempt-{k}")).exists():
        k += 1
    folder.rename(target)
    return target


def earlier_attempts(folder: Path) -> list[str]:
    return sorted(str(p) for p in folder.parent.glob(f"{folder.name}.attempt-*"))


def _own_endpoint(sc, transport: str) -> str | None:
    """Over Zenoh, a free loopback port of this run's own when all its nodes are its children: two
    workers starting runs at once would otherwise both find the scenario's port free, then collide."""
    if transport != "zenoh" or sc.transport.external_nodes:
        return None
    from cosim.bus.zenoh_bus import free_loopback_endpoint
    return free_loopback_endpoint()


def run_point(name: str, key: str, scenario_data: dict[str, Any], scenario_dir: str, sweep_dir: str,
              transport: str, run_plots: bool) -> dict[str, Any]:
    """Run one point into SWEEP_DIR/runs/NAME; return its record (status, run id, summary or error).

    The run's modules are imported here, not at this module's import: the sweep's own process
    submits this function without loading SUMO and the FMU stack itself."""
    from cosim.control import tuning
    from cosim.master import RunOptions, run_scenario

    with _RUN_LOCK:
        tuning.DEFAULT_WORKERS = 1
        folder = Path(sweep_dir) / "runs" / name
        moved = move_aside(folder)
        folder.mkdir(parents=True)
        record: dict[str, Any] = {"name": name, "key": key, "run_dir": str(folder), "host": socket.gethostname(),
                                  "pid": os.getpid(), "attempts": len(earlier_attempts(folder)) + 1,
                                  "earlier_attempts": earlier_attempts(folder)}
        if moved is not None:
            record["moved_aside"] = str(moved)
        t0 = time.perf_counter()
        record["started_unix_s"] = time.time()
        try:
            sc = scenario_from_dict(scenario_data, where=f"sweep run {name}")
            opt = RunOptions(transport=transport, out=folder, progress=False, plots=run_plots, animation=False,
                             endpoint=_own_endpoint(sc, transport))
            result = run_scenario(sc, Path(scenario_dir), opt)
            record.update(status="done", error=None, summary=result.summary)
        except Exception as e:  # noqa: BLE001 - a failed run is recorded; the sweep goes on
            summary_file = folder / "summary.json"
            summary = None
            if summary_file.is_file():
                try:
                    summary = json.loads(summary_file.read_text())
                except ValueError:
                    summary = None
            record.update(status="failed", error=f"{type(e).__name__}: {e}", summary=summary)
        record["task_wall_s"] = time.perf_counter() - t0
        record["ended_unix_s"] = time.time()
        record["run_id"] = (record.get("summary") or {}).get("run_id")
        (folder / RECORD_FILE).write_text(json.dumps(record, indent=1, default=str, allow_nan=True))
        return record
