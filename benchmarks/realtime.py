"""Real-time factor of the default scenario: in-process and over Zenoh, without traffic and with 50 + 50.

    .venv/bin/python benchmarks/realtime.py [--scenario NAME] [--ticks N] [--skip-zenoh] [--live]

Prints one line per configuration (real-time factor, mean tick, ratio to the
in-process run without traffic measured first in this process) and, per
configuration, the share of a tick each component takes (traffic = SUMO step
and snapshot, sensors/navigation/control = node calls including transport,
vehicle = FMU doStep, ego = moving the ego in SUMO, master = the loop's own
work: progress, zones, the CSV row). With traffic, the top-up of vehicles and
persons (every second) is outside the components but inside the wall time. Targets: >= 600x in-process without traffic, 75x with traffic,
60x over Zenoh.

Over Zenoh it also prints what bus authentication costs a tick: every frame
of the run from tick 0 on is recorded, then sealed and opened again on its own
(each frame is sealed once by its sender and opened once by its receiver, and
the lock step waits for both). Target: at most 5 % of the tick.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
import time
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


class AuthClock:
    """What bus authentication adds to a tick: the frames of the run, recorded from the first tick, sealed and
    opened again afterwards (each frame is sealed once by its sender and opened once by its receiver), timed
    on their own so the figure is the work itself, not the machine's scheduling of Zenoh's threads."""

    def __init__(self) -> None:
        self.bodies: list[bytes] = []
        self.wrapped = False

    def observer(self, inner=None):
        def observe(master, tick, phase):
            if not self.wrapped and hasattr(master.transport, "_sealer"):
                sealer, opener = master.transport._sealer, master.transport._opener
                seal, open_ = sealer.seal, opener.open

                def recorded_seal(body):
                    self.bodies.append(bytes(body))
                    return seal(body)

                def recorded_open(frame):
                    body = open_(frame)
                    self.bodies.append(bytes(body))
                    return body
                sealer.seal, opener.open = recorded_seal, recorded_open
                self.wrapped = True
            if inner is not None:
                inner(master, tick, phase)
        return observe

    def seconds(self, repeats: int = 5) -> float:
        """The least time, over ``repeats``, to seal and open every recorded frame once."""
        from cosim.bus.auth import REQUESTS, Opener, Sealer, new_secret
        best = float("inf")
        for _ in range(repeats):
            secret = new_secret()
            sealer, opener = Sealer(secret, REQUESTS), Opener(secret, REQUESTS)
            t0 = time.perf_counter()
            for body in self.bodies:
                opener.open(sealer.seal(body))
            best = min(best, time.perf_counter() - t0)
        return best


def one_run(sc, scenario_dir, transport: str, traffic: bool, ticks: int | None, out: Path) -> dict:
    sc = dataclasses.replace(sc, traffic=dataclasses.replace(sc.traffic, vehicles_per_hour=0.0, persons_per_hour=0.0))
    auth = AuthClock()
    observer = keep_traffic(50, 50) if traffic else None
    opt = RunOptions(transport=transport, out=out, progress=False, plots=False, animation=False, max_ticks=ticks,
                     endpoint=free_loopback_endpoint() if transport == "zenoh" else None,
                     tick_observer=auth.observer(observer) if transport == "zenoh" else observer,
                     stop_when_lost=False)
    s = run_scenario(sc, scenario_dir, opt).summary
    if auth.wrapped:
        s["auth_us_per_tick"] = 1e6 * auth.seconds() / max(1, s["ticks"])
        s["auth_frames_per_tick"] = len(auth.bodies) / max(1, s["ticks"])
        s["auth_bytes_per_tick"] = sum(map(len, auth.bodies)) / max(1, s["ticks"])
    log = out / "log.csv"
    import numpy as np
    from cosim.report.runlog import read_log
    rows = read_log(log)
    s["mean_vehicles"] = float(np.mean(rows["n_vehicles"]))
    s["mean_persons"] = float(np.mean(rows["n_persons"]))
    return s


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
    ap.add_argument("--live", action="store_true", help="also run in process with `cosim run --live`'s publisher "
                                                         "and no viewer: what publishing costs when nobody watches")
    args = ap.parse_args()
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
    for (transport, traffic), s in results.items():
        if "auth_us_per_tick" in s:
            print(f"bus authentication over {transport}{' + traffic' if traffic else ''}: "
                  f"{s['auth_us_per_tick']:.1f} us per tick to seal and open {s['auth_frames_per_tick']:.1f} frames "
                  f"({s['auth_bytes_per_tick']:.0f} B) = {100 * s['auth_us_per_tick'] / s['tick_mean_us']:.2f} % "
                  "of the tick (target <= 5 %)")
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
