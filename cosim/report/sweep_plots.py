"""A sweep's plots: each metric against each axis, the spread over seeds as boxes, and the share at the goal.

Input is the sweep table's rows (dicts, as in sweep.csv); only finished runs
count. One figure per axis: a box per axis value (every run at that value:
the seeds, and the other axes' values), the runs as dots over it, and the
share of runs that reached the goal as bars. A sweep with no axis (seeds
only) gets one figure over all its runs.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any, Sequence

import numpy as np

#: (summary key, axis label, scale) of the plotted metrics
METRICS: tuple[tuple[str, str, float], ...] = (
    ("duration_s", "duration (s)", 1.0),
    ("distance_driven_m", "distance driven (m)", 1.0),
    ("cross_track_error_rms_m", "cross-track error rms (m)", 1.0),
    ("estimate_error_rms_m", "estimate error rms (m)", 1.0),
    ("energy_used_J", "energy used (kJ)", 1e-3),
    ("mean_velocity_kmh", "mean speed (km/h)", 1.0),
    ("collisions", "contacts", 1.0),
    ("red_lights_run", "red lights run", 1.0),
)


def axis_label(value: Any) -> str:
    if isinstance(value, str):
        return Path(value).stem or value
    if isinstance(value, float) and value.is_integer():
        return str(int(value))
    return json.dumps(value) if isinstance(value, (list, dict)) else str(value)


def _key(value: Any) -> str:
    return json.dumps(value, sort_keys=True, default=str)


def axis_groups(rows: Sequence[dict[str, Any]], axis: str | None) -> list[tuple[str, list[dict[str, Any]], int]]:
    """(label, finished rows, all rows) per value of the axis, in first-seen order; None: one group of all.

    Every row places its value, so a value whose runs all failed still has its place (and a 0 share)."""
    if axis is None:
        return [("all runs", [r for r in rows if r.get("status") == "done"], len(rows))] if rows else []
    order: dict[str, list] = {}
    for r in rows:
        k = _key(r.get(axis))
        if k not in order:
            order[k] = [axis_label(r.get(axis)), [], 0]
        order[k][2] += 1
        if r.get("status") == "done":
            order[k][1].append(r)
    return [tuple(v) for v in order.values()]


def goal_share(group: Sequence[dict[str, Any]], total: int) -> float:
    """Share of a value's runs that reached the goal (failed runs count as not reaching it)."""
    if total <= 0:
        return math.nan
    return sum(1 for r in group if r.get("reached_goal") in (True, "True", "true", 1)) / total


def _values(group: Sequence[dict[str, Any]], key: str, scale: float) -> np.ndarray:
    out = []
    for r in group:
        v = r.get(key)
        if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(float(v)):
            out.append(float(v) * scale)
    return np.asarray(out, float)


def plot_axis(rows: Sequence[dict[str, Any]], axis: str | None, path: Path) -> Path:
    """One figure: every metric against the axis (boxes over its values) and the share at the goal."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = axis_groups(rows, axis)
    labels = [label for label, _, _ in groups]
    pos = np.arange(1, len(groups) + 1)
    n_panels = len(METRICS) + 1
    ncols = 3
    nrows = math.ceil(n_panels / ncols)
    fig, axs = plt.subplots(nrows, ncols, figsize=(4.6 * ncols, 3.3 * nrows), squeeze=False)
    title = f"{len(rows)} runs against {axis}" if axis else f"{len(rows)} runs (seeds)"
    fig.suptitle(title + "  (box: spread over seeds and other axes; dots: runs)", fontsize=11)
    rng = np.random.default_rng(0)  # only the dots' sideways jitter
    ax = axs[0][0]
    shares = [goal_share(g, total) for _, g, total in groups]
    ax.bar(pos, [0 if math.isnan(s) else s for s in shares], color="#4c9a5b", width=0.6)
    for x, s, (_, g, total) in zip(pos, shares, groups):
        ax.text(x, (0 if math.isnan(s) else s) + 0.03, f"{round(s * total) if total else 0}/{total}",
                ha="center", fontsize=8)
    ax.set_ylim(0, 1.15)
    ax.set_ylabel("share that reached the goal")
    for i, (key, ylabel, scale) in enumerate(METRICS, start=1):
        ax = axs[i // ncols][i % ncols]
        data = [_values(g, key, scale) for _, g, _ in groups]
        present = [(p, d) for p, d in zip(pos, data) if d.size]
        if present:
            ax.boxplot([d for _, d in present], positions=[p for p, _ in present], widths=0.5,
                       showfliers=False, medianprops={"color": "#c0392b"})
            for p, d in present:
                ax.plot(p + rng.uniform(-0.12, 0.12, d.size), d, "o", ms=3, color="#1f4e79", alpha=0.7)
        else:
            ax.text(0.5, 0.5, "no finished run", transform=ax.transAxes, ha="center")
        ax.set_ylabel(ylabel)
    for i in range(n_panels):
        ax = axs[i // ncols][i % ncols]
        ax.set_xticks(pos)
        ax.set_xticklabels(labels, rotation=20 if max((len(t) for t in labels), default=0) > 8 else 0, fontsize=8)
        ax.set_xlim(0.4, len(groups) + 0.6)
        ax.set_xlabel(axis or "")
        ax.ticklabel_format(axis="y", useOffset=False, style="plain")
        ax.grid(axis="y", alpha=0.3)
    for j in range(n_panels, nrows * ncols):
        axs[j // ncols][j % ncols].axis("off")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_sweep_plots(rows: Sequence[dict[str, Any]], axes: Sequence[str], out_dir: Path) -> list[Path]:
    """plots/<axis>.png for each axis (plots/seeds.png when there is none)."""
    out_dir = Path(out_dir)
    if not axes:
        return [plot_axis(rows, None, out_dir / "seeds.png")]
    return [plot_axis(rows, a, out_dir / f"{re.sub(r'[^A-Za-z0-9._-]+', '-', a)}.png") for a in axes]
