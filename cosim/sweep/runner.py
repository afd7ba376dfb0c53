"""`cosim sweep SPEC.toml`: expand the sweep, skip the runs already done, run the rest on the engine.

Every run's scenario is validated before the engine starts (a bad axis value
fails the command with nothing run); the nets and FMUs are checked while a
local cluster starts, and a missing one stops it before any run. The sweep folder holds runs/NAME/ (each a normal
run folder, plus sweep_run.json), sweep.csv (rewritten as runs end),
sweep.parquet, sweep.json and plots/. Rerunning the command on the same
folder skips every run whose folder holds a finished run with the run id
this run would get (same scenario, map, net, FMU and versions) and retries
the failed ones.
"""

from __future__ import annotations

import datetime as _dt
import json
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cosim import paths
from cosim.errors import NodeError
from cosim.run_identity import package_versions, run_id_for
from cosim.scenario import load_scenario, scenario_folder, scenario_from_dict, scenario_to_dict
from cosim.sweep import results
from cosim.sweep.spec import RunPoint, SweepError, SweepSpec, apply_overrides, expand, load_spec, point_key
from cosim.sweep.results import RECORD_FILE
from cosim.sweep.worker import RUN_MODULES, run_point


class SweepRunsFailed(NodeError):
    """Some runs of a sweep failed (each is recorded with its error); the others are done."""


@dataclass
class PlannedRun:
    point: RunPoint
    scenario_data: dict[str, Any]
    scenario_dir: Path
    key: str


@dataclass
class SweepOutcome:
    out_dir: Path
    rows: list[dict[str, Any]]
    done: int = 0
    failed: int = 0
    skipped: int = 0
    wall_s: float = 0.0
    engine: dict[str, Any] = field(default_factory=dict)


def _scenario_ref(ref: str, spec_dir: Path) -> str:
    """A scenario of the spec: a path next to the sweep file wins over a name under scenarios/."""
    p = Path(ref)
    if not p.is_absolute() and (spec_dir / p).is_file():
        return str(spec_dir / p)
    return ref


def plan_runs(spec: SweepSpec) -> list[PlannedRun]:
    """Every run of the spec with its scenario built and validated (a SweepError names what is wrong)."""
    spec_dir = Path(spec.source).parent
    bases: dict[str, tuple[dict[str, Any], Path]] = {}
    for ref in spec.scenarios:
        full = _scenario_ref(ref, spec_dir)
        bases[ref] = (scenario_to_dict(load_scenario(full)), scenario_folder(full))
    planned = []
    for point in expand(spec):
        base, folder = bases[point.scenario]
        data = apply_overrides(base, point.overrides, where=f"{spec.source}: run {point.name}")
        planned.append(PlannedRun(point, data, folder, point_key(data)))
    return planned


def check_parts(runs: list[PlannedRun], source: str) -> None:
    """What `cosim run` checks before a run, once per distinct net and vehicle: the SUMO net is there,
    the FMU opens and maps (a stale built-in FMU is built here, once, not by two workers at a time)."""
    from cosim.report.scenario_check import require_net_file
    from cosim.vehicle import check_vehicle

    checked: set[str] = set()
    for run in runs:
        sc = scenario_from_dict(run.scenario_data)
        for what, check in (("net", lambda: require_net_file(sc, run.scenario_dir, f"{source}: run {run.point.name}")),
                            ("vehicle", lambda: check_vehicle(sc.vehicle, run.scenario_dir, build=True))):
            part = run.scenario_data["map"] if what == "net" else run.scenario_data["vehicle"]
            tag = what + json.dumps(part, sort_keys=True) + str(run.scenario_dir)
            if tag not in checked:
                check()
                checked.add(tag)


def default_sweep_dir(spec_path: Path) -> Path:
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    return paths.RUNS_DIR / f"sweep-{spec_path.stem}-{stamp}"


def prepare_out_dir(out_dir: Path) -> None:
    """A new or empty folder, or an earlier sweep's folder (resumed); anything else is refused."""
    if out_dir.exists() and not out_dir.is_dir():
        raise SweepError(f"--out {out_dir}: is a file; give a folder")
    if out_dir.is_dir() and any(out_dir.iterdir()) and not (out_dir / "sweep.json").is_file():
        raise SweepError(f"--out {out_dir}: holds other files and no sweep.json (not a sweep folder); give a new "
                         "or empty folder, or an earlier sweep's folder to resume it")
    (out_dir / "runs").mkdir(parents=True, exist_ok=True)


def finished_record(out_dir: Path, run: PlannedRun, versions: dict[str, str]) -> dict[str, Any] | None:
    """The record of a finished run of this point already in the folder with the run id this run would get
    (same scenario, map, net, FMU and versions), else None."""
    f = out_dir / "runs" / run.point.name / RECORD_FILE
    if not f.is_file():
        return None
    try:
        rec = json.loads(f.read_text())
    except ValueError:
        return None
    if rec.get("status") != "done" or rec.get("key") != run.key or not rec.get("run_id"):
        return None
    expected = run_id_for(scenario_from_dict(run.scenario_data, where=run.point.name), run.scenario_dir, versions)
    return rec if rec["run_id"] == expected else None


class _SweepState:
    """The sweep's table as it fills: a row and a status per run, written out after each change."""

    def __init__(self, spec: SweepSpec, planned: list[PlannedRun], out: Path, outcome: SweepOutcome) -> None:
        self.spec, self.planned, self.out, self.outcome = spec, planned, out, outcome
        self.rows: dict[int, dict[str, Any]] = {}
        self.status: dict[int, dict[str, Any]] = {}
        self.versions: dict[str, Any] = {}

    def record(self, run: PlannedRun, rec: dict[str, Any], skipped: bool) -> None:
        self.rows[run.point.index] = results.run_row(run.point, rec)
        self.status[run.point.index] = _status(run, rec, skipped=skipped)
        if rec.get("status") == "done" and not self.versions.get("python"):
            self.versions.update((rec.get("summary") or {}).get("versions") or {})
        if skipped:
            self.outcome.skipped += 1
        elif rec.get("status") == "done":
            self.outcome.done += 1
        else:
            self.outcome.failed += 1

    def table(self) -> list[dict[str, Any]]:
        return [self.rows[i] for i in sorted(self.rows)]

    def save(self, final: bool = False) -> None:
        o, table = self.outcome, self.table()
        cols = results.columns_of(table, list(self.spec.axes))
        results.write_csv(self.out / "sweep.csv", table, cols)
        results.write_json(self.out / "sweep.json", {
            "spec": self.spec.to_json(), "versions": self.versions, "engine": o.engine,
            "runs": [self.status[i] for i in sorted(self.status)],
            "counts": {"runs": len(self.planned), "done": o.done + o.skipped, "failed": o.failed,
                       "skipped": o.skipped, "pending": len(self.planned) - len(self.status)},
            "finished": final})
        if final:
            results.write_parquet(self.out / "sweep.parquet", table, cols)


def _start_engine(address: str | None, workers: int | None, todo: list[PlannedRun], source: str):
    """The engine, started while the runs' parts are checked; a failed check stops it and raises."""
    from cosim.sweep.engine import Engine

    with ThreadPoolExecutor(max_workers=1) as starter:
        starting = starter.submit(Engine, address, workers=workers, n_runs=len(todo), preload=RUN_MODULES)
        try:
            check_parts(todo, source)
        except BaseException:
            try:
                starting.result().close()
            except Exception:  # noqa: BLE001 - the check's error is the one to show
                pass
            raise
        return starting.result()


def _run_on_engine(engine, todo: list[PlannedRun], state: _SweepState, progress: bool) -> None:
    """Submit every run, record each as it ends (a run the engine lost too: never silently)."""
    out, spec = state.out, state.spec
    info = engine.info()
    state.outcome.engine = {"scheduler": info.scheduler, "local": info.local, "workers": info.workers,
                            **engine.versions()}
    state.versions.update(engine.versions())
    by_key = {f"cosim-run-{r.point.name}-{r.key}": r for r in todo}
    jobs = [(k, (r.point.name, r.key, r.scenario_data, str(r.scenario_dir), str(out.resolve()),
                 spec.transport, spec.run_plots)) for k, r in by_key.items()]
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=len(todo), desc=f"sweep ({info.workers} workers)", unit="run", file=sys.stderr)
    state.save()
    finished = engine.run_all(run_point, jobs)
    _load_report_libraries()  # while the first runs go, not after the last
    for key, rec, engine_error in finished:
        run = by_key[key]
        if rec is None:  # e.g. its workers died more often than the engine retries
            folder = out / "runs" / run.point.name
            rec = {"status": "failed", "error": f"engine: {engine_error}", "run_dir": str(folder),
                   "attempts": len(list(folder.parent.glob(f"{folder.name}.attempt-*"))) + 1,
                   "run_id": None, "summary": None}
        state.record(run, rec, skipped=False)
        state.save()
        if bar is not None:
            bar.update(1)
            bar.set_postfix(done=state.outcome.done, failed=state.outcome.failed)
    if bar is not None:
        bar.close()


def run_sweep(spec_path: str | Path, out_dir: str | Path | None = None, address: str | None = None,
              workers: int | None = None, progress: bool = True) -> SweepOutcome:
    """The whole sweep; returns what happened (`sweep_command` turns failed runs into an exit code)."""
    t0 = time.perf_counter()
    spec = load_spec(spec_path)
    planned = plan_runs(spec)
    out = Path(out_dir) if out_dir is not None else default_sweep_dir(Path(spec_path))
    prepare_out_dir(out)
    outcome = SweepOutcome(out_dir=out, rows=[])
    state = _SweepState(spec, planned, out, outcome)
    todo: list[PlannedRun] = []
    versions = package_versions()
    for run in planned:
        rec = finished_record(out, run, versions)
        if rec is None:
            todo.append(run)
        else:
            state.record(run, rec, skipped=True)
    state.save()
    closing = None
    if todo:
        engine = _start_engine(address, workers or spec.workers, todo, spec.source)
        try:
            _run_on_engine(engine, todo, state, progress)
        except BaseException:
            engine.close()
            raise
        # the cluster stops (its workers exit) while the table and plots are written
        closing = threading.Thread(target=engine.close, name="sweep-engine-close")
        closing.start()
    outcome.rows = state.table()
    state.save(final=True)
    from cosim.report.sweep_plots import write_sweep_plots
    axes = list(spec.axes) + (["scenario"] if len(spec.scenarios) > 1 else [])
    write_sweep_plots(outcome.rows, axes, out / "plots")
    if closing is not None:
        closing.join()
    outcome.wall_s = time.perf_counter() - t0
    return outcome


def _load_report_libraries() -> None:
    """Import what the final table and plots need (pyarrow, matplotlib): seconds the sweep would
    otherwise spend after its last run."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot  # noqa: F401
    import pyarrow.parquet  # noqa: F401


def _status(run: PlannedRun, rec: dict[str, Any], skipped: bool) -> dict[str, Any]:
    return {"index": run.point.index, "name": run.point.name, "scenario": run.point.scenario,
            "seed": run.point.seed, "axes": run.point.axis_values, "status": rec.get("status"),
            "run_id": rec.get("run_id"), "error": rec.get("error"), "attempts": rec.get("attempts", 1),
            "earlier_attempts": rec.get("earlier_attempts", []), "run_dir": rec.get("run_dir"),
            "skipped": skipped, "key": run.key}


def sweep_command(spec_path: Path, out: Path | None, address: str | None, workers: int | None,
                  progress: bool = True) -> None:
    """`cosim sweep`: run, print the counts and where the table is; non-zero exit when a run failed."""
    outcome = run_sweep(spec_path, out, address=address, workers=workers, progress=progress)
    print(f"sweep: {outcome.done} run(s) done, {outcome.skipped} already done (skipped), {outcome.failed} failed, "
          f"in {outcome.wall_s:.1f} s")
    print(f"table: {outcome.out_dir / 'sweep.csv'}  plots: {outcome.out_dir / 'plots'}")
    failed = [r for r in outcome.rows if r.get("status") != "done"]
    if failed:
        lines = "\n".join(f"  {r['name']}: {r.get('error')}" for r in failed[:10])
        raise SweepRunsFailed(f"{len(failed)} run(s) failed (recorded in sweep.json with their error):\n{lines}\n"
                              f"rerun the same command with --out {outcome.out_dir} to retry only those")
