"""libsumo calls the traffic stage makes per tick, by function (those of the ego's link facts apart), and the
time of the link facts.

    .venv/bin/python benchmarks/traffic_calls.py [--scenario NAME] [--ticks N] [--traffic] [--runs N]

Runs the scenario in process like benchmarks/realtime.py (its own demand off; --traffic keeps about 50
vehicles and 50 persons in SUMO), with SUMO's API wrapped so that every call made inside the bridge's step
is counted, and apart the calls made by the link facts (LinkWatch's count_road_users, facts and leader_id).
Unlike wall time, the counts do not depend on the machine's load: they say what the traffic
stage asks of SUMO. Then --runs further runs without the wrapper time the link facts (LinkWatch's
count_road_users, facts and leader_id, perf counters around the three calls) and the traffic stage;
the best run is printed.
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import sys
import tempfile
import time
from pathlib import Path

from cosim.master import DEFAULT_SCENARIO, RunOptions, run_scenario
from cosim.scenario import load_scenario, scenario_folder
from cosim.traffic import bridge as bridge_module
from cosim.traffic import link_facts

sys.path.insert(0, str(Path(__file__).resolve().parent))
from realtime import keep_traffic  # noqa: E402

DOMAINS = ("vehicle", "lane", "edge", "person", "simulation", "trafficlight", "route", "junction", "vehicletype")


class CountedSumo:
    """libsumo with every call of its domains counted while ``counting`` is set (``calls``), those made while
    ``in_links`` is set also in ``link_calls``."""

    __name__ = "libsumo"

    def __init__(self):
        import libsumo

        self._sumo = libsumo
        self.calls: collections.Counter = collections.Counter()
        self.link_calls: collections.Counter = collections.Counter()
        self.counting = False
        self.in_links = False

    def __getattr__(self, name):
        value = getattr(self._sumo, name)
        if name not in DOMAINS:
            return value
        outer = self

        class Domain:
            def __getattr__(self, fn):
                function = getattr(value, fn)
                key = f"{name}.{fn}"

                def counted(*args, **kwargs):
                    if outer.counting:
                        outer.calls[key] += 1
                        if outer.in_links:
                            outer.link_calls[key] += 1
                    return function(*args, **kwargs)
                return counted
        return Domain()


def one_run(sc, scenario_dir, ticks: int, traffic: bool) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        opt = RunOptions(transport="inprocess", out=Path(tmp), progress=False, plots=False, animation=False,
                         max_ticks=ticks, tick_observer=keep_traffic(50, 50) if traffic else None,
                         stop_when_lost=False)
        return run_scenario(sc, scenario_dir, opt).summary


LINK_FACTS = ("count_road_users", "facts", "leader_id")


def count_calls(sc, scenario_dir, ticks: int, traffic: bool) -> tuple[int, CountedSumo]:
    sumo = CountedSumo()
    open_api, step = bridge_module.SumoBridge._open_api, bridge_module.SumoBridge.step
    originals = {n: getattr(link_facts.LinkWatch, n) for n in LINK_FACTS if hasattr(link_facts.LinkWatch, n)}

    def in_links(function):
        def wrapper(*args, **kwargs):
            sumo.in_links = True
            try:
                return function(*args, **kwargs)
            finally:
                sumo.in_links = False
        return wrapper

    def counted_step(self):
        sumo.counting = True
        try:
            return step(self)
        finally:
            sumo.counting = False
    bridge_module.SumoBridge._open_api = lambda self: sumo
    bridge_module.SumoBridge.step = counted_step
    for n, f in originals.items():
        setattr(link_facts.LinkWatch, n, in_links(f))
    try:
        s = one_run(sc, scenario_dir, ticks, traffic)
    finally:
        bridge_module.SumoBridge._open_api, bridge_module.SumoBridge.step = open_api, step
        for n, f in originals.items():
            setattr(link_facts.LinkWatch, n, f)
    return s["ticks"], sumo


def time_link_facts(sc, scenario_dir, ticks: int, traffic: bool, runs: int) -> tuple[float, float]:
    """Best over ``runs`` runs: (us per tick in the link facts, us per tick of the traffic stage)."""
    spent = [0]
    originals = {n: getattr(link_facts.LinkWatch, n) for n in LINK_FACTS if hasattr(link_facts.LinkWatch, n)}

    def timed(function):
        def wrapper(*args, **kwargs):
            t0 = time.perf_counter_ns()
            try:
                return function(*args, **kwargs)
            finally:
                spent[0] += time.perf_counter_ns() - t0
        return wrapper
    for n, f in originals.items():
        setattr(link_facts.LinkWatch, n, timed(f))
    best_facts, best_stage = float("inf"), float("inf")
    try:
        for _ in range(runs):
            spent[0] = 0
            s = one_run(sc, scenario_dir, ticks, traffic)
            best_facts = min(best_facts, spent[0] / 1e3 / s["ticks"])
            best_stage = min(best_stage, s["tick_breakdown"]["traffic"]["mean_us"])
    finally:
        for n, f in originals.items():
            setattr(link_facts.LinkWatch, n, f)
    return best_facts, best_stage


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenario", default=DEFAULT_SCENARIO)
    ap.add_argument("--ticks", type=int, default=1500)
    ap.add_argument("--traffic", action="store_true", help="keep about 50 vehicles and 50 persons in SUMO")
    ap.add_argument("--runs", type=int, default=3, help="timed runs after the counted one (best is printed)")
    args = ap.parse_args()
    sc = load_scenario(args.scenario)
    sc = dataclasses.replace(sc, traffic=dataclasses.replace(sc.traffic, vehicles_per_hour=0.0, persons_per_hour=0.0))
    scenario_dir = scenario_folder(args.scenario)
    one_run(sc, scenario_dir, 50, False)  # warm-up: FMU, numba caches
    ticks, sumo = count_calls(sc, scenario_dir, args.ticks, args.traffic)
    print(f"scenario {sc.name}{' with 50 vehicles + 50 persons' if args.traffic else ''}: {ticks} ticks; "
          "libsumo calls inside the traffic stage per tick (in the link facts | all):")
    for name, n in sorted(sumo.calls.items(), key=lambda kv: (-kv[1], kv[0])):
        print(f"  {name:40} {sumo.link_calls[name] / ticks:7.3f} | {n / ticks:7.3f}   ({n} in the run)")
    print(f"  {'all':40} {sum(sumo.link_calls.values()) / ticks:7.3f} | {sum(sumo.calls.values()) / ticks:7.3f}")
    if args.runs:
        facts_us, stage_us = time_link_facts(sc, scenario_dir, args.ticks, args.traffic, args.runs)
        print(f"best of {args.runs} runs: link facts {facts_us:.1f} us per tick, traffic stage {stage_us:.1f} us "
              "per tick")
    return 0


if __name__ == "__main__":
    sys.exit(main())
