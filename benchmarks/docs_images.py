"""Re-make the README's pictures in docs/ from a run of our own campus map (maps/campus, no ../shared data).

Runs the default scenario (campus_lights_stops) in process into a temporary folder, with its plots and its
animation, then takes path_map.png, events.png and energy.png as docs/campus_*.png and a still of the
animation while the car waits at the red light. Without --update (as `make bench` runs it) it only says
whether each picture in docs/ is still what the code draws (the share of pixels that differ); with --update
it writes them.

    .venv/bin/python benchmarks/docs_images.py --update   # -> docs/
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from cosim.master import RunOptions, run_scenario  # noqa: E402
from cosim.paths import SCENARIOS_DIR  # noqa: E402
from cosim.report.animation import animation_frame  # noqa: E402
from cosim.report.map_render import write_png  # noqa: E402
from cosim.report.outcome import load_outcome  # noqa: E402
from cosim.scenario import load_scenario  # noqa: E402

SCENARIO = "campus_lights_stops"
PLOTS = ("path_map.png", "events.png", "energy.png")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs")
    ap.add_argument("--update", action="store_true", help="write the pictures (default: compare with them)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="docs-run-") as tmp:
        run, made = Path(tmp) / "run", Path(tmp) / "made"
        made.mkdir()
        run_scenario(load_scenario(SCENARIO), SCENARIOS_DIR,
                     RunOptions(transport="inprocess", out=run, progress=False, plots=True, animation=True))
        for name in PLOTS:
            shutil.copy(run / name, made / f"campus_{name}")
        waits = load_outcome(run).red_light_waits
        t_still = waits[0].time_s + 0.5 * waits[0].duration_s if waits else 20.0
        write_png(made / "campus_animation_frame.png", animation_frame(run, t_still))
        for p in sorted(made.iterdir()):
            target = args.out / p.name
            if args.update:
                args.out.mkdir(parents=True, exist_ok=True)
                shutil.copy(p, target)
                print(f"{target}: {target.stat().st_size / 1e3:.0f} kB written")
            else:
                print(f"{target}: {_difference(p, target)}")
    return 0


def _difference(new: Path, old: Path) -> str:
    import cv2
    import numpy as np

    if not old.is_file():
        return "missing (run with --update)"
    a, b = cv2.imread(str(new)), cv2.imread(str(old))
    if a.shape != b.shape:
        return f"differs: {b.shape[1]} x {b.shape[0]} px, the code draws {a.shape[1]} x {a.shape[0]} (--update)"
    share = float(np.mean(np.any(a != b, axis=-1)))
    return "up to date" if share == 0 else f"{100 * share:.2f} % of pixels differ (--update)"


if __name__ == "__main__":
    sys.exit(main())
