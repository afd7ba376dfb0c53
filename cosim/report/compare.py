"""`cosim compare RUN_DIR...`: runs side by side: key figures, time per control reason, paths and speeds overlaid.

The figures and the reason times are pure (summaries and log columns in,
tables out); loading the folders and writing compare.csv / compare.png sit
at the edge. A sweep folder stands for all its runs (runs/*/ that hold a
summary.json), in their index order.
"""

from __future__ import annotations

import csv
import datetime as _dt
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from cosim.errors import CosimError
from cosim.report.runlog import read_log

#: (summary key, column heading) of the side-by-side table, in order
KEY_FIGURES: tuple[tuple[str, str], ...] = (
    ("reached_goal", "reached goal"),
    ("end_reason", "end"),
    ("duration_s", "duration s"),
    ("distance_driven_m", "distance m"),
    ("cross_track_error_rms_m", "tracking rms m"),
    ("cross_track_error_max_m", "tracking max m"),
    ("estimate_error_rms_m", "estimate rms m"),
    ("estimate_error_max_m", "estimate max m"),
    ("collisions", "contacts"),
    ("red_lights_run", "red lights"),
    ("stop_signs_run", "stop signs"),
    ("energy_used_J", "energy J"),
    ("real_time_factor", "real-time x"),
)


@dataclass
class RunView:
    """What compare reads of one run folder."""

    label: str
    folder: Path
    summary: dict[str, Any]
    log: dict[str, np.ndarray]


def run_folders(paths: Sequence[Path]) -> list[Path]:
    """The run folders named, a sweep folder expanded to its runs; a folder that is neither is an error."""
    out: list[Path] = []
    for p in map(Path, paths):
        if (p / "summary.json").is_file():
            out.append(p)
        elif (p / "sweep.json").is_file():
            runs = sorted(d for d in (p / "runs").iterdir() if (d / "summary.json").is_file()
                          and ".attempt-" not in d.name) if (p / "runs").is_dir() else []
            if not runs:
                raise CosimError(f"{p}: a sweep folder with no finished run under runs/")
            out.extend(runs)
        else:
            raise CosimError(f"{p}: not a run folder (no summary.json) nor a sweep folder (no sweep.json); "
                             "give folders written by `cosim run` or `cosim sweep`")
    if not out:
        raise CosimError("cosim compare: give at least one run folder or a sweep folder")
    return out


def load_runs(folders: Sequence[Path]) -> list[RunView]:
    views = []
    for f in folders:
        summary = json.loads((f / "summary.json").read_text())
        log = read_log(f / "log.csv") if (f / "log.csv").is_file() else {}
        views.append(RunView(label=f.name, folder=f, summary=summary, log=log))
    return views


def reason_times(log: dict[str, np.ndarray], dt_s: float) -> dict[str, float]:
    """Seconds spent under each control reason (the log's reason column), largest first."""
    reasons = log.get("reason")
    if reasons is None or len(reasons) == 0:
        return {}
    names, counts = np.unique(np.asarray([str(r) for r in reasons]), return_counts=True)
    pairs = sorted(zip(names, counts), key=lambda p: (-p[1], p[0]))
    return {str(n): float(c) * dt_s for n, c in pairs}


def log_dt(log: dict[str, np.ndarray]) -> float:
    t = log.get("time_s")
    if t is None or len(t) < 2:
        return 0.1
    return float(np.median(np.diff(t)))


def distance_along(log: dict[str, np.ndarray]) -> np.ndarray:
    """Distance driven at each row (m), from the true positions (kidnap jumps left out)."""
    x, y = np.asarray(log["x_m"], float), np.asarray(log["y_m"], float)
    step = np.hypot(np.diff(x), np.diff(y))
    ev = log.get("event")
    if ev is not None:
        step[np.array(["kidnap" in str(e) for e in ev[1:]], bool)] = 0.0
    return np.concatenate([[0.0], np.cumsum(step)])


def compare_table(runs: Sequence[RunView]) -> tuple[list[str], list[list[Any]]]:
    """Header and one row per run: the key figures, then seconds per control reason (every reason seen)."""
    per_run = [reason_times(r.log, log_dt(r.log)) for r in runs]
    reasons: list[str] = []
    for t in per_run:
        reasons += [k for k in t if k not in reasons]
    header = ["run"] + [h for _, h in KEY_FIGURES] + [f"{r} s" for r in reasons]
    rows = []
    for r, times in zip(runs, per_run):
        rows.append([r.label] + [r.summary.get(k) for k, _ in KEY_FIGURES] + [times.get(x, 0.0) for x in reasons])
    return header, rows


def _fmt(v: Any) -> str:
    if isinstance(v, bool) or v is None:
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            return str(v)
        return f"{v:.0f}" if abs(v) >= 1000 else f"{v:.3g}" if abs(v) < 0.01 and v else f"{v:.2f}"
    return str(v)


def format_table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """The table as text: one figure per line, one run per column (#1, #2, ... named first)."""
    names = [f"#{i}" for i in range(1, len(rows) + 1)]
    lines = [f"{n} {row[0]}" for n, row in zip(names, rows)]
    width0 = max(len(h) for h in header)
    widths = [max(len(n), max((len(_fmt(row[i])) for i in range(1, len(header))), default=0))
              for n, row in zip(names, rows)]
    lines.append(" " * width0 + "  " + "  ".join(n.rjust(w) for n, w in zip(names, widths)))
    for i, h in enumerate(header[1:], start=1):
        lines.append(h.ljust(width0) + "  " + "  ".join(_fmt(row[i]).rjust(w) for row, w in zip(rows, widths)))
    return "\n".join(lines)


def plot_overlay(runs: Sequence[RunView], path: Path) -> Path:
    """Driven paths (x, y) overlaid on the left, speed over distance on the right; one colour per run,
    labelled #1, #2, ... as in the printed table (the legend, outside the axes, names the folders)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_xy, ax_v) = plt.subplots(1, 2, figsize=(13, 5.5 + 0.2 * math.ceil(len(runs) / 3)),
                                      gridspec_kw={"width_ratios": [1, 1.4]})
    cmap = plt.get_cmap("tab10" if len(runs) <= 10 else "viridis")
    for i, r in enumerate(runs):
        if not r.log or "x_m" not in r.log or len(r.log["x_m"]) == 0:
            continue
        c = cmap(i % 10) if len(runs) <= 10 else cmap(i / max(1, len(runs) - 1))
        x, y = r.log["x_m"], r.log["y_m"]
        ax_xy.plot(x, y, "-", color=c, lw=1.4, alpha=0.85, label=f"#{i + 1} {r.label}")
        ax_xy.plot(x[0], y[0], "o", color=c, ms=5)
        ax_xy.plot(x[-1], y[-1], "s", color=c, ms=5)
        ax_v.plot(distance_along(r.log), 3.6 * np.asarray(r.log["v_mps"], float), "-", color=c, lw=1.2,
                  alpha=0.85)
    ax_xy.set_aspect("equal", adjustable="datalim")
    ax_xy.set_xlabel("x (m, east)")
    ax_xy.set_ylabel("y (m, north)")
    ax_xy.set_title("driven paths (circle: start, square: end)")
    ax_xy.grid(alpha=0.3)
    ax_v.set_xlabel("distance driven (m)")
    ax_v.set_ylabel("speed (km/h)")
    ax_v.set_title("speed over distance")
    ax_v.grid(alpha=0.3)
    fig.legend(*ax_xy.get_legend_handles_labels(), loc="lower center", fontsize=7,
               ncol=min(3, max(1, len(runs))), frameon=False)
    rows = math.ceil(len(runs) / 3)
    fig.tight_layout(rect=(0, min(0.45, 0.035 * rows + 0.02), 1, 1))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_table_csv(path: Path, header: Sequence[str], rows: Sequence[Sequence[Any]]) -> Path:
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for r in rows:
            w.writerow(["" if v is None else repr(v) if isinstance(v, float) else v for v in r])
    return path


def compare_command(paths: Sequence[Path], out: Path | None = None) -> Path:
    """`cosim compare`: print the table; write compare.csv and compare.png into ``out``."""
    runs = load_runs(run_folders(paths))
    if out is None:
        from cosim import paths as project_paths
        stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y%m%dT%H%M%SZ")
        out = project_paths.RUNS_DIR / f"compare-{stamp}"
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    header, rows = compare_table(runs)
    print(format_table(header, rows))
    write_table_csv(out / "compare.csv", header, rows)
    plot_overlay(runs, out / "compare.png")
    print(f"outputs: {out / 'compare.csv'}, {out / 'compare.png'}")
    return out
