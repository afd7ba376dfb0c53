"""Real-time factor of the default scenario: in-process and over Zenoh, without traffic and with 50 + 50.

    .venv/bin/python benchmarks/realtime.py [--scenario NAME] [--ticks N] [--skip-zenoh] [--auth-pairs N] [--live]

Prints one line per configuration (real-time factor, mean tick, ratio to the
in-process run without traffic measured first in this process) and, per
configuration, the share of a tick each component takes (traffic = SUMO step
and snapshot, sensors/navigation/control = node calls including transport,
vehicle = FMU doStep, ego = moving the ego in SUMO, master = the loop's own
work: progress, zones, the CSV row). With traffic, the top-up of vehicles and
persons (every second) is outside the components but inside the wall time.
Targets: >= 600x in-process without traffic, 75x with traffic, 60x over Zenoh.

Over Zenoh it also prints what bus authentication costs a tick (target: at
most 5 %), two ways:

- in place: the master and every node time their own sealing and opening of
  the frames of the ticks (cosim.bus.auth.AuthClock: the master's summary and
  each node's closing log line), summed per tick. Each frame is sealed once by
  its sender and opened once by its receiver, and the lock step waits for both;
- whole ticks: ``--auth-pairs`` pairs of Zenoh runs without traffic, one with
  authentication and one without (PlainBus: frames passed through unchanged);
  the two runs of a pair go at the same time, in two processes, so that both
  see the same load of a shared machine; the mean tick of each and their ratio.

A tight loop sealing and opening the same frames says far less (about 1 us a
frame): a node that has just woken runs the same code several times slower.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from cosim.bus.zenoh_session import free_loopback_endpoint
from cosim.master import COMPONENTS, DEFAULT_SCENARIO, RunOptions, run_scenario
from cosim.scenario import load_scenario, scenario_folder

TARGETS = {("inprocess", False): 600.0, ("inprocess", True): 75.0, ("zenoh", False): 60.0, ("zenoh", True): None}


def keep_traffic(n_vehicles: int, n_persons: int):
    """A tick observer that keeps about n vehicles and n persons in SUMO (tops up every second)."""
    def observe(master, tick, phase):
        if phase != "traffic" or master.bridge is None or tick % 10:
            return
        snap = master.snapshot
        missing_v = n_vehicles - len(snap.vehicle_ids)
        missing_p = n_persons - len(snap.person_ids)
        if missing_v > 0:
            master.bridge.add_random_vehicles(missing_v)
        if missing_p > 0:
            master.bridge.add_crossing_persons(missing_p)
    return observe


#: the lines a node logs when a run closes (cosim.bus.auth.AuthClock.describe)
_NODE_AUTH_LINE = re.compile(r"node (\S+): run \S+: authentication in the ticks: (\d+) frames opened, [\d.]+ us each; "
                             r"(\d+) sealed, [\d.]+ us each; ([\d.]+) us in all")

#: a module without authentication, for comparison runs only: frames go out and come in as they are
_PLAIN_BUS = '''"""Sealer and Opener that pass frames through unchanged (benchmarks/realtime.py's comparison runs)."""


class PlainSealer:
    _last_frame = b""

    def __init__(self, secret, direction):
        pass

    def prepare(self):
        pass

    def seal(self, body):
        return body


class PlainOpener:
    def __init__(self, secret, direction):
        pass

    def open(self, frame):
        return frame


def install(module):
    module.Sealer, module.Opener = PlainSealer, PlainOpener
'''
#: imported first by a child node's interpreter when the folder is on its PYTHONPATH
_SITECUSTOMIZE = "import cosim.bus.auth, plain_bus\nplain_bus.install(cosim.bus.auth)\n"


class PlainBus:
    """A Zenoh run without bus authentication, for comparison only (the product has no such switch).

    The master's Sealer and Opener pass frames through unchanged, and so do the child nodes': a
    ``sitecustomize`` module on their PYTHONPATH swaps the classes before ``cosim.bus.zenoh_node`` imports
    them. ``with PlainBus(folder): one_run(...)``; everything else about the run is the same.
    """

    def __init__(self, folder: Path) -> None:
        self.folder = Path(folder) / "plain_bus"
        self.folder.mkdir(parents=True, exist_ok=True)
        (self.folder / "plain_bus.py").write_text(_PLAIN_BUS)
        (self.folder / "sitecustomize.py").write_text(_SITECUSTOMIZE)

    def __enter__(self) -> "PlainBus":
        import importlib.util

        import cosim.bus.zenoh_bus as zenoh_bus
        spec = importlib.util.spec_from_file_location("plain_bus", self.folder / "plain_bus.py")
        plain = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(plain)
        self._saved = (zenoh_bus.Sealer, zenoh_bus.Opener, os.environ.get("PYTHONPATH"))
        plain.install(zenoh_bus)
        os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (str(self.folder), self._saved[2]) if p)
        return self

    def __exit__(self, *exc) -> None:
        import cosim.bus.zenoh_bus as zenoh_bus
        zenoh_bus.Sealer, zenoh_bus.Opener, pythonpath = self._saved
        if pythonpath is None:
            os.environ.pop("PYTHONPATH", None)
        else:
            os.environ["PYTHONPATH"] = pythonpath


def auth_in_place(summary: dict, out: Path) -> dict:
    """Sealing and opening in the ticks, as the master and each node timed them: us per tick and per node."""
    master = summary["transport_detail"].get("auth", {})
    per = {"master": master.get("total_us", 0.0)}
    frames = master.get("opened", 0) + master.get("sealed", 0)
    for log in sorted((out / "nodes").glob("*.log")):
        for m in _NODE_AUTH_LINE.finditer(log.read_text()):
            per[m.group(1)] = float(m.group(4))
            frames += int(m.group(2)) + int(m.group(3))
    ticks = max(1, summary["ticks"])
    return {"us_per_tick": sum(per.values()) / ticks, "frames_per_tick": frames / ticks,
            "us_per_tick_by_process": {k: v / ticks for k, v in per.items()}}


def one_run(sc, scenario_dir, transport: str, traffic: bool, ticks: int | None, out: Path) -> dict:
    sc = dataclasses.replace(sc, traffic=dataclasses.replace(sc.traffic, vehicles_per_hour=0.0, persons_per_hour=0.0))
    observer = keep_traffic(50, 50) if traffic else None
    opt = RunOptions(transport=transport, out=out, progress=False, plots=False, animation=False, max_ticks=ticks,
                     endpoint=free_loopback_endpoint() if transport == "zenoh" else None,
                     tick_observer=observer, stop_when_lost=False)
    s = run_scenario(sc, scenario_dir, opt).summary
    if transport == "zenoh":
        s["auth_in_place"] = auth_in_place(s, out)
    log = out / "log.csv"
    import numpy as np
    from cosim.report.runlog import read_log
    rows = read_log(log)
    s["mean_vehicles"] = float(np.mean(rows["n_vehicles"]))
    s["mean_persons"] = float(np.mean(rows["n_persons"]))
    return s


def run_pair(scenario: str, ticks: int, folder: Path) -> tuple[dict, dict]:
    """A Zenoh run (no traffic) with authentication and one without, at the same time in two processes (each
    with its own master and nodes): on a machine shared with other work, runs one after the other see
    different loads, two at once see the same one."""
    procs = {}
    for auth in ("on", "off"):
        cmd = [sys.executable, __file__, "--scenario", scenario, "--ticks", str(ticks), "--pair-member", auth,
               "--pair-out", str(folder / auth)]
        procs[auth] = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)
    out = {}
    for auth, p in procs.items():
        text, _ = p.communicate()
        if p.returncode != 0:
            raise SystemExit(f"the {auth} run of {folder.name} failed (exit {p.returncode})")
        out[auth] = json.loads(text.strip().splitlines()[-1])
    return out["on"], out["off"]


def pair_member(scenario: str, ticks: int, auth: str, out: Path) -> int:
    """One run of a pair (run_pair): prints its summary's figures as one JSON line."""
    sc = load_scenario(scenario)
    out.mkdir(parents=True, exist_ok=True)
    if auth == "on":
        s = one_run(sc, scenario_folder(scenario), "zenoh", False, ticks or None, out / "run")
    else:
        with PlainBus(out):
            s = one_run(sc, scenario_folder(scenario), "zenoh", False, ticks or None, out / "run")
    keep = ("ticks", "tick_mean_us", "auth_in_place", "real_time_factor", "end_reason")
    print(json.dumps({k: s[k] for k in keep}))
    return 0


def live_run(sc, scenario_dir, ticks: int | None, out: Path) -> dict:
    """An in-process run with the --live publisher as its tick observer and nobody subscribed."""
    from cosim.bus.live import LivePublisher

    sc = dataclasses.replace(sc, traffic=dataclasses.replace(sc.traffic, vehicles_per_hour=0.0, persons_per_hour=0.0))
    publisher = LivePublisher(out, sc.simulation.dt_s)
    opt = RunOptions(transport="inprocess", out=out, progress=False, plots=False, animation=False, max_ticks=ticks,
                     tick_observer=publisher, stop_when_lost=False)
    s = run_scenario(sc, scenario_dir, opt).summary
    publisher.close()
    s["frames_sent"] = publisher.frames_sent
    s["observer_s"] = publisher.observer_s
    return s


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenario", default=DEFAULT_SCENARIO)
    ap.add_argument("--ticks", type=int, default=1500, help="stop after N ticks (default 1500; 0 = the whole run)")
    ap.add_argument("--skip-zenoh", action="store_true")
    ap.add_argument("--auth-pairs", type=int, default=3,
                    help="pairs of Zenoh runs (no traffic), one with bus authentication and one without, each pair "
                         "at the same time (default 3)")
    ap.add_argument("--pair-member", choices=["on", "off"], help=argparse.SUPPRESS)
    ap.add_argument("--pair-out", type=Path, help=argparse.SUPPRESS)


    ap.add_argument("--live", action="store_true", help="also run in process with `cosim run --live`'s publisher "
                                                         "and no viewer: what publishing costs when nobody watches")
    args = ap.parse_args()
    if args.pair_member:
        return pair_member(args.scenario, args.ticks, args.pair_member, args.pair_out)
    sc = load_scenario(args.scenario)
    scenario_dir = scenario_folder(args.scenario)
    configs = [("inprocess", False), ("inprocess", True)]
    if not args.skip_zenoh:
        configs += [("zenoh", False), ("zenoh", True)]
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        # a warm-up run: FMU build, numba caches, stp tuning cache
        one_run(sc, scenario_dir, "inprocess", False, 50, Path(tmp) / "warmup")
        for i, (transport, traffic) in enumerate(configs):
            results[(transport, traffic)] = one_run(sc, scenario_dir, transport, traffic, args.ticks or None,
                                                    Path(tmp) / f"run{i}")
        pairs = [run_pair(args.scenario, args.ticks, Path(tmp) / f"pair{i}")
                 for i in range(0 if args.skip_zenoh else args.auth_pairs)]


        if args.live:  # alternated with plain runs, best of 3 each: a shared machine's noise hits both alike
            lives, plains = [], []
            for k in range(3):
                plains.append(one_run(sc, scenario_dir, "inprocess", False, args.ticks or None, Path(tmp) / f"p{k}"))
                lives.append(live_run(sc, scenario_dir, args.ticks or None, Path(tmp) / f"live{k}"))
            live = max(lives, key=lambda s: s["real_time_factor"])
            plain = max(plains, key=lambda s: s["real_time_factor"])
    base = results[("inprocess", False)]["real_time_factor"]
    if args.live:
        print(f"--live, no viewer (best of 3, alternated): {live['ticks']} ticks, real-time factor "
              f"{live['real_time_factor']:.0f} against {plain['real_time_factor']:.0f} without --live "
              f"(ratio {live['real_time_factor'] / plain['real_time_factor']:.2f}); "
              f"loop wall time {live['wall_time_s']:.2f} s against {plain['wall_time_s']:.2f} s; "
              f"{live['frames_sent']} frames sent; {1e6 * live['observer_s'] / live['ticks']:.1f} us per tick in the observer")
    print(f"scenario {sc.name}: real-time factor (ratio to in-process without traffic)")
    print(f"{'transport':10} {'traffic':>16} {'ticks':>6} {'tick_us':>8} {'RTF':>7} {'ratio':>6} {'target':>7}  end")
    for (transport, traffic), s in results.items():
        tgt = TARGETS[(transport, traffic)]
        label = f"{s['mean_vehicles']:.0f} veh {s['mean_persons']:.0f} per" if traffic else "none"
        print(f"{transport:10} {label:>16} {s['ticks']:6d} {s['tick_mean_us']:8.0f} {s['real_time_factor']:7.0f} "
              f"{s['real_time_factor'] / base:6.2f} {('%.0fx' % tgt) if tgt else '-':>7}  {s['end_reason']}")
    print()
    print("bus authentication over zenoh, timed in place (inside the master and each node; frames of the ticks):")
    in_place = [(f"zenoh{' + traffic' if traffic else ''}", s) for (transport, traffic), s in results.items()
                if transport == "zenoh"]
    in_place += [(f"zenoh, pair {i + 1}", on) for i, (on, off) in enumerate(pairs)]
    for name, s in in_place:
        a = s["auth_in_place"]
        by = ", ".join(f"{k} {v:.1f}" for k, v in a["us_per_tick_by_process"].items())
        print(f"  {name:22} {a['us_per_tick']:6.1f} us per tick ({a['frames_per_tick']:.0f} seals and opens; {by}) = "
              f"{100 * a['us_per_tick'] / s['tick_mean_us']:4.2f} % of a {s['tick_mean_us']:.0f} us tick "
              "(target <= 5 %)")
    if pairs:
        print("bus authentication over zenoh, whole ticks with it on and off (each pair: two runs at the same time):")
        added = []
        for i, (on, off) in enumerate(pairs):
            added.append(on["tick_mean_us"] / off["tick_mean_us"] - 1)
            print(f"  pair {i + 1}: on {on['tick_mean_us']:6.0f} us, off {off['tick_mean_us']:6.0f} us per tick: "
                  f"{100 * added[-1]:+5.1f} %")
        print(f"  on vs off over {len(pairs)} pairs: {100 * min(added):+.1f} .. {100 * max(added):+.1f} %, "
              f"median {100 * statistics.median(added):+.1f} % (target <= 5 %)")
    print()
    print("share of a tick per component (mean us / share):")
    print(f"{'config':26}" + "".join(f"{c:>17}" for c in COMPONENTS))
    for (transport, traffic), s in results.items():
        tb = s["tick_breakdown"]
        name = f"{transport}{' + traffic' if traffic else ''}"
        print(f"{name:26}" + "".join(f"{tb[c]['mean_us']:9.0f} {100 * tb[c]['share']:5.1f}% " for c in COMPONENTS))
    print()
    print("node step time over the transport (mean / p99 us):")
    for (transport, traffic), s in results.items():
        nodes = s["node_step_time_s"]
        name = f"{transport}{' + traffic' if traffic else ''}"
        print(f"{name:26}" + "  ".join(f"{n} {v['mean_s'] * 1e6:.0f}/{v['p99_s'] * 1e6:.0f}" for n, v in nodes.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
