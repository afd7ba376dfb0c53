"""Your own campus, measured: both shipped OSM campuses imported into a temporary folder, a scenario
from one street to another with `cosim scenario new`, checked, and run once in-process.

Prints per campus the wall time of each step, the planned and driven distance, whether the first
run reached the goal, and its contacts. Needs ../shared/osm (the project's OSM extracts).

    .venv/bin/python benchmarks/campus_scenarios.py
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
OSM_DIR = ROOT.parent / "shared" / "osm"
#: campus -> (--from, --to): streets that a car can drive between (the nets have parts no road joins)
ROUTES = {
    "uce_quito": ("Bolivia", "N23"),
    "montgomery_college_rockville": ("Mannakee Street", "North Campus Drive"),
}


def cosim(*args: str) -> tuple[float, str]:
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "cosim.cli", *args], cwd=ROOT, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"cosim {' '.join(args)} failed ({done.returncode}):\n{done.stderr}")
    return time.perf_counter() - t0, done.stdout


def main() -> None:
    if not OSM_DIR.is_dir():
        raise SystemExit(f"{OSM_DIR} not found: this benchmark needs the project's ../shared/osm extracts")
    import json

    print(f"{'campus':30} {'import':>7} {'new':>6} {'check':>6} {'run':>6}  {'planned':>8} {'driven':>8}  goal  contacts")
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        for campus, (start, goal) in ROUTES.items():
            t_import, _ = cosim("import", "osm", str(OSM_DIR / f"{campus}.osm"), "--name", campus,
                                "--out-root", str(root))
            scen = root / "scenarios" / f"{campus}.toml"
            t_new, out = cosim("scenario", "new", str(root / "maps" / campus), "--from", start, "--to", goal,
                               "--out", str(scen))
            planned = float(out.split("planned ")[1].split(" m")[0])
            t_check, _ = cosim("check", str(scen))
            run_dir = root / "runs" / campus
            t_run, _ = cosim("run", str(scen), "--transport", "inprocess", "--out", str(run_dir), "--no-plots",
                             "--no-animation", "--no-progress")
            s = json.loads((run_dir / "summary.json").read_text())
            print(f"{campus:30} {t_import:6.1f}s {t_new:5.1f}s {t_check:5.1f}s {t_run:5.1f}s  {planned:7.0f}m "
                  f"{s['distance_driven_m']:7.0f}m  {'yes' if s['reached_goal'] else 'NO ':4}  "
                  f"{s['collisions']} ({', '.join(f'{k} {n}' for k, n in s['contacts_by_kind'].items())})")


if __name__ == "__main__":
    main()
