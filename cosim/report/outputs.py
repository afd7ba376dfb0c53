"""After a run: its figures, the plots (report/plots.py) and the animation (report/animation.py).

Both read only the run folder (scenario.toml, log.csv, plan_paths.csv, traffic.npz) and the map it names,
so they can be re-made for any finished or crashed run: ``python -m cosim.report.outputs RUN_DIR`` (which
writes report.md again too).
"""

from __future__ import annotations

import sys
from pathlib import Path

from cosim.report.animation import write_animation
from cosim.report.plots import write_plots

def write_figures(out_dir: Path, plots: bool = True, animation: bool = True) -> list[str]:
    """Plots and animation of a run folder; returns the problems met (each also printed), [] when all went well."""
    problems = []
    for wanted, fn, what in ((plots, write_plots, "plots"), (animation, write_animation, "animation")):
        if not wanted:
            continue
        try:
            fn(Path(out_dir))
        except Exception as e:  # noqa: BLE001 - a figure must not lose the run; the problem is reported
            msg = f"{what}: {type(e).__name__}: {e}"
            print(f"warning: {msg}", file=sys.stderr)
            problems.append(msg)
    return problems


if __name__ == "__main__":
    from cosim.report.outcome import write_outcome_report

    for d in sys.argv[1:]:
        write_outcome_report(Path(d))
        print(write_figures(Path(d)) or f"{d}: report.md and figures written")

