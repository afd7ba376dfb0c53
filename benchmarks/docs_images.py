"""Re-make the README's pictures in docs/ from a run of our own campus map (maps/campus, no ../shared data).

Runs the default scenario (campus_lights_stops) in process into a temporary folder, with its plots and its
animation, then copies path_map.png, events.png and energy.png to docs/campus_*.png and writes a still of the
animation while the car waits at the red light. Prints each file and its size.

    .venv/bin/python benchmarks/docs_images.py            # -> docs/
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
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="docs-run-") as tmp:
        run = Path(tmp) / "run"
        run_scenario(load_scenario(SCENARIO), SCENARIOS_DIR,
                     RunOptions(transport="inprocess", out=run, progress=False, plots=True, animation=True))
        written = []
        for name in PLOTS:
            written.append(Path(shutil.copy(run / name, args.out / f"campus_{name}")))
        waits = load_outcome(run).red_light_waits
        t_still = waits[0].time_s + 0.5 * waits[0].duration_s if waits else 20.0
        written.append(write_png(args.out / "campus_animation_frame.png", animation_frame(run, t_still)))
    for p in written:
        print(f"{p.relative_to(ROOT) if p.is_relative_to(ROOT) else p}: {p.stat().st_size / 1e3:.0f} kB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
