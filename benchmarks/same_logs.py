"""Do the shipped scenarios give the same log.csv, byte for byte, as at another commit?

Checks out REV into a temporary folder (git archive), builds its FMUs, runs every
shipped scenario there and here with the same transport, and compares log.csv
byte for byte and summary.json without its wall-clock figures. Prints one row
per scenario and exits 1 when any differs.

    .venv/bin/python benchmarks/same_logs.py --against e3b4bd9
    .venv/bin/python benchmarks/same_logs.py --against main --transport zenoh --scenario track_basic

A refactor that must not change behaviour is checked with it against the commit
before the refactor. The runs of REV are kept under --cache (one folder per
commit and transport), so repeating the check only reruns the working tree.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: summary keys that are wall-clock measurements or per-run randomness, not results
VOLATILE_KEYS = {"wall_time_s", "setup_wall_time_s", "real_time_factor", "bus_run_id", "node_step_time_s",
                 "tick_breakdown", "tick_mean_us"}
VOLATILE_NESTED = {"plan": {"plan_time_s"}, "stp": {"seconds", "source"}}


#: over Zenoh, also what depends on how the nodes started (instance ids, port, discovery pings sent)
VOLATILE_ZENOH = {"transport_detail"}
#: bus counters that a newer commit adds; compared only when both runs have them
ADDED_BUS_COUNTERS = {"unauthenticated_dropped", "replayed_dropped"}


def comparable_summary(path: Path) -> dict:
    """summary.json without the figures that change from run to run (timings, the bus's random id)."""
    d = json.loads(path.read_text())
    for k in VOLATILE_KEYS:
        d.pop(k, None)
    if d.get("transport") == "zenoh":
        for k in VOLATILE_ZENOH:
            d.pop(k, None)
        if isinstance(d.get("bus"), dict):
            d["bus"].pop("messages_sent", None)
    for k, sub in VOLATILE_NESTED.items():
        if isinstance(d.get(k), dict):
            for s in sub:
                d[k].pop(s, None)
    return d


def checkout(rev: str, dest: Path) -> str:
    """Extract commit REV into dest; returns its full hash."""
    sha = subprocess.run(["git", "rev-parse", rev], cwd=ROOT, check=True, capture_output=True,
                         text=True).stdout.strip()
    dest.mkdir(parents=True, exist_ok=True)
    archive = subprocess.run(["git", "archive", sha], cwd=ROOT, check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(dest)], input=archive, check=True)
    return sha


def cosim(tree: Path, *args: str) -> subprocess.CompletedProcess:
    """Run the cosim command of the package in ``tree`` (not the installed one)."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    env.pop("COSIM_ROOT", None)
    return subprocess.run([sys.executable, "-m", "cosim.cli", *args], cwd=tree, env=env, capture_output=True,
                          text=True)


def run_all(tree: Path, scenarios: list[str], transport: str, out_root: Path) -> None:
    built = cosim(tree, "build-fmu", "--fmi", "both")
    if built.returncode != 0:
        raise SystemExit(f"building the FMUs in {tree} failed:\n{built.stderr}")
    for name in scenarios:
        out = out_root / name
        summary = out / "summary.json"
        if summary.is_file() and json.loads(summary.read_text()).get("end_reason") != "error":
            continue  # a finished run of this tree; one that failed is run again
        if out.exists():
            shutil.rmtree(out)
        r = cosim(tree, "run", name, "--transport", transport, "--no-plots", "--no-animation", "--no-progress",
                  "--out", str(out))
        if r.returncode != 0:
            print(f"  {tree.name}: {name} exited {r.returncode}: {r.stderr.strip()[-400:]}", file=sys.stderr)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", default="HEAD", help="the commit to compare with (any git revision; default HEAD)")
    ap.add_argument("--scenario", action="append", help="a scenario name (default: every scenarios/*.toml)")
    ap.add_argument("--transport", default="inprocess", choices=["inprocess", "zenoh"])
    ap.add_argument("--cache", type=Path, default=Path(tempfile.gettempdir()) / "cosim-same-logs",
                    help="where the runs of --against are kept")
    args = ap.parse_args()
    scenarios = args.scenario or sorted(p.stem for p in (ROOT / "scenarios").glob("*.toml"))

    with tempfile.TemporaryDirectory() as tmp:
        old_tree = Path(tmp) / "old"
        sha = checkout(args.against, old_tree)
        old_runs = args.cache / f"{sha[:12]}-{args.transport}"
        print(f"runs of {sha[:12]} in {old_runs}")
        run_all(old_tree, scenarios, args.transport, old_runs)
    new_runs = Path(tempfile.mkdtemp(prefix="cosim-same-logs-new-"))
    run_all(ROOT, scenarios, args.transport, new_runs)

    print(f"{'scenario':28s} {'log.csv':22s} {'summary.json':14s} run id (old -> new)")
    differ = 0
    for name in scenarios:
        a, b = old_runs / name, new_runs / name
        if not (a / "log.csv").is_file() or not (b / "log.csv").is_file():
            print(f"{name:28s} missing run")
            differ += 1
            continue
        la, lb = (a / "log.csv").read_bytes(), (b / "log.csv").read_bytes()
        same_log = la == lb
        sa, sb = comparable_summary(a / "summary.json"), comparable_summary(b / "summary.json")
        for k in ADDED_BUS_COUNTERS:  # new counters (zero in a clean run) are no difference from an old commit
            if isinstance(sa.get("bus"), dict) and isinstance(sb.get("bus"), dict) and k not in sa["bus"]:
                sb["bus"].pop(k, None)
        ids = (sa.pop("run_id", None), sb.pop("run_id", None))
        same_summary = sa == sb
        log_txt = f"identical ({len(la)} B)" if same_log else "DIFFERS"
        sum_txt = "identical" if same_summary else "DIFFERS: " + ", ".join(
            sorted(k for k in set(sa) | set(sb) if sa.get(k) != sb.get(k)))
        id_txt = ids[0] if ids[0] == ids[1] else f"{ids[0]} -> {ids[1]}"
        print(f"{name:28s} {log_txt:22s} {sum_txt:14s} {id_txt}")
        differ += not (same_log and same_summary)
    print(f"{len(scenarios) - differ} of {len(scenarios)} scenarios identical (new runs in {new_runs})")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
