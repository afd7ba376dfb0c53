"""`cosim sweep SPEC.toml`: expand the sweep, skip the runs already done, run the rest on the engine.

Every run is validated before the engine starts (a bad axis value fails the
command with nothing run). The sweep folder holds runs/NAME/ (each a normal
run folder, plus sweep_run.json), sweep.csv (rewritten as runs end),
sweep.parquet, sweep.json and plots/. Rerunning the command on the same
folder skips every run whose folder holds a finished run of the same
scenario (its run id is kept) and retries the failed ones.
"""

from __future__ import annotations

import datetime as _dt
import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cosim import paths
from cosim.errors import NodeError
from cosim.scenario import load_scenario, scenario_folder, scenario_from_dict, scenario_to_dict
from cosim.sweep import results
from cosim.sweep.spec import RunPoint, SweepError, SweepSpec, apply_overrides, expand, load_spec, point_key
from cosim.sweep.worker import RECORD_FILE, run_point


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
    from cosim.report.scenario_check import require_net_file
    from cosim.vehicle import check_vehicle

    spec_dir = Path(spec.source).parent
    bases: dict[str, tuple[dict[str, Any], Path]] = {}
    for ref in spec.scenarios:
        full = _scenario_ref(ref, spec_dir)
        bases[ref] = (scenario_to_dict(load_scenario(full)), scenario_folder(full))
    planned = []
    checked: set[str] = set()
    for point in expand(spec):
        base, folder = bases[point.scenario]
        data = apply_overrides(base, point.overrides, where=f"{spec.source}: run {point.name}")
        sc = scenario_from_dict(data)
        for what, check in (("net", lambda: require_net_file(sc, folder, f"{spec.source}: run {point.name}")),
                            ("vehicle", lambda: check_vehicle(sc.vehicle, folder, build=True))):
            tag = what + json.dumps(data["map"] if what == "net" else data["vehicle"], sort_keys=True) + str(folder)
            if tag not in checked:  # built here once (the FMU), not by two workers at the same time
                check()
                checked.add(tag)
        planned.append(PlannedRun(point, data, folder, point_key(data)))
    return planned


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


def finished_record(out_dir: Path, run: PlannedRun) -> dict[str, Any] | None:
    """The record of a finished run of this point already in the folder (same scenario), else None."""
    f = out_dir / "runs" / run.point.name / RECORD_FILE
    if not f.is_file():
        return None
    try:
        rec = json.loads(f.read_text())
    except ValueError:
        return None
    if rec.get("status") == "done" and rec.get("key") == run.key and rec.get("run_id"):
        return rec
    return None


def run_sweep(spec_path: str | Path, out_dir: str | Path | None = None, address: str | None = None,
              workers: int | None = None, progress: bool = True) -> SweepOutcome:
    """The whole sweep; returns what happened (raises SweepRunsFailed at the end if a run failed)."""
    t0 = time.perf_counter()
    spec = load_spec(spec_path)
    planned = plan_runs(spec)
    out = Path(out_dir) if out_dir is not None else default_sweep_dir(Path(spec_path))
    prepare_out_dir(out)
    axes = list(spec.axes) + (["scenario"] if len(spec.scenarios) > 1 else [])
    outcome = SweepOutcome(out_dir=out, rows=[])
    rows: dict[int, dict[str, Any]] = {}
    status: dict[int, dict[str, Any]] = {}
    versions: dict[str, Any] = {}
    todo: list[PlannedRun] = []
    for run in planned:
        rec = finished_record(out, run)
        if rec is None:
            todo.append(run)
            continue
        rows[run.point.index] = results.run_row(run.point, rec)
        status[run.point.index] = _status(run, rec, skipped=True)
        versions = versions or dict((rec.get("summary") or {}).get("versions") or {})
        outcome.skipped += 1

    def save(final: bool = False) -> None:
        table = [rows[i] for i in sorted(rows)]
        cols = results.columns_of(table, list(spec.axes))
        results.write_csv(out / "sweep.csv", table, cols)
        results.write_json(out / "sweep.json", {
            "spec": spec.to_json(), "versions": versions, "engine": outcome.engine,
            "runs": [status[i] for i in sorted(status)],
            "counts": {"runs": len(planned), "done": outcome.done + outcome.skipped, "failed": outcome.failed,
                       "skipped": outcome.skipped, "pending": len(planned) - len(status)},
            "finished": final})
        if final:
            results.write_parquet(out / "sweep.parquet", table, cols)

    save()
    if todo:
        from cosim.sweep.engine import Engine

        by_key = {f"cosim-run-{r.point.name}-{r.key}": r for r in todo}
        jobs = [(k, (r.point.name, r.key, r.scenario_data, str(r.scenario_dir), str(out.resolve()),
                     spec.transport, spec.run_plots)) for k, r in by_key.items()]
        bar = None
        with Engine(address, workers=workers or spec.workers, n_runs=len(todo)) as engine:
            info = engine.info()
            outcome.engine = {"scheduler": info.scheduler, "local": info.local, "workers": info.workers,
                              **engine.versions()}
            versions.update(engine.versions())
            if progress:
                from tqdm import tqdm
                bar = tqdm(total=len(todo), desc=f"sweep ({info.workers} workers)", unit="run", file=sys.stderr)
            save()
            for key, rec, engine_error in engine.run_all(run_point, jobs):
                run = by_key[key]
                if rec is None:  # the engine lost the run (e.g. its workers died): recorded, never silent
                    folder = out / "runs" / run.point.name
                    rec = {"status": "failed", "error": f"engine: {engine_error}", "run_dir": str(folder),
                           "attempts": len(list(folder.parent.glob(f"{folder.name}.attempt-*"))) + 1,
                           "run_id": None, "summary": None}
                rows[run.point.index] = results.run_row(run.point, rec)
                status[run.point.index] = _status(run, rec, skipped=False)
                if rec.get("status") == "done":
                    outcome.done += 1
                    if not versions.get("python"):
                        versions.update((rec.get("summary") or {}).get("versions") or {})
                else:
                    outcome.failed += 1
                save()
                if bar is not None:
                    bar.update(1)
                    bar.set_postfix(done=outcome.done, failed=outcome.failed)
        if bar is not None:
            bar.close()
    outcome.rows = [rows[i] for i in sorted(rows)]
    save(final=True)
    from cosim.report.sweep_plots import write_sweep_plots
    write_sweep_plots(outcome.rows, axes, out / "plots")
    outcome.wall_s = time.perf_counter() - t0
    return outcome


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
