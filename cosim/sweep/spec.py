"""A sweep file (TOML) and its expansion into runs: pure, no engine, no SUMO.

    base = "track_basic"            # a scenario name or path (or: scenarios = ["a", "b"])
    seeds = 4                       # simulation.seed = 1..4 for every point (or a list: [3, 7])
    transport = "inprocess"         # or "zenoh": each run's nodes as processes
    [set]                           # fixed overrides, the same for every run
    "simulation.end_time_s" = 120
    [axes]                          # one run per combination of the values (times the seeds)
    "traffic.vehicles_per_hour" = [0, 60]
    "events.wet_road.0.mu" = [0.5, 0.3]   # a list item by its index

Dotted names follow the scenario file's own tables; every changed scenario
is validated by the scenario model, so a bad value is the model's error, and
a name the scenario does not have is an error naming it. Relative paths in
values (a `vehicle.fmu`) start at the base scenario's folder, as the
scenario's own do.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cosim.errors import CosimError
from cosim.scenario import ScenarioError, scenario_from_dict, scenario_to_dict

SPEC_KEYS = ("base", "scenarios", "seeds", "axes", "set", "transport", "run_plots", "workers")
TRANSPORTS = ("inprocess", "zenoh")


class SweepError(CosimError, ValueError):
    """A sweep file that cannot be run: the message names the key and the fix."""

    exit_code = 2


@dataclass(frozen=True)
class SweepSpec:
    """A parsed sweep file."""

    scenarios: tuple[str, ...]
    seeds: tuple[int, ...]
    #: dotted scenario field -> its values, in the file's order
    axes: dict[str, tuple[Any, ...]] = field(default_factory=dict)
    #: dotted scenario field -> one value, for every run
    fixed: dict[str, Any] = field(default_factory=dict)
    transport: str = "inprocess"
    #: write each run's plots (the animation never: a sweep makes many runs)
    run_plots: bool = False
    #: worker processes of the local cluster (bounded by the cores); None = one per core
    workers: int | None = None
    #: the file it came from (its folder is where relative scenario paths start)
    source: str = "<sweep>"

    def to_json(self) -> dict[str, Any]:
        return {"scenarios": list(self.scenarios), "seeds": list(self.seeds),
                "axes": {k: list(v) for k, v in self.axes.items()}, "set": dict(self.fixed),
                "transport": self.transport, "run_plots": self.run_plots, "workers": self.workers,
                "source": self.source}


@dataclass(frozen=True)
class RunPoint:
    """One run of a sweep: which scenario, which overrides (axes, fixed, seed), and its folder name."""

    index: int
    scenario: str
    #: the axis values of this point (dotted name -> value), without the seed
    axis_values: dict[str, Any]
    seed: int
    #: every override applied to the scenario: the fixed ones, the axis values, simulation.seed
    overrides: dict[str, Any]
    name: str


def parse_spec(text: str, source: str = "<sweep>") -> SweepSpec:
    """Read a sweep file's text; every mistake is a SweepError naming the key."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise SweepError(f"{source}: not valid TOML: {e}") from None
    unknown = sorted(set(data) - set(SPEC_KEYS))
    if unknown:
        raise SweepError(f"{source}: unknown key(s) {unknown}; a sweep file has {', '.join(SPEC_KEYS)}")
    if ("base" in data) == ("scenarios" in data):
        raise SweepError(f"{source}: give either base = \"SCENARIO\" or scenarios = [\"A\", \"B\"] (one of them)")
    if "base" in data:
        if not isinstance(data["base"], str) or not data["base"]:
            raise SweepError(f"{source}: base must be a scenario name or path (a string), got {data['base']!r}")
        scenarios = (data["base"],)
    else:
        sc = data["scenarios"]
        if not isinstance(sc, list) or not sc or not all(isinstance(s, str) and s for s in sc):
            raise SweepError(f"{source}: scenarios must be a non-empty list of scenario names or paths")
        scenarios = tuple(sc)
    seeds = _seeds(data.get("seeds", 1), source)
    axes: dict[str, tuple[Any, ...]] = {}
    raw_axes = data.get("axes", {})
    if not isinstance(raw_axes, dict):
        raise SweepError(f"{source}: [axes] must be a table of \"dotted.name\" = [values]")
    for name, values in raw_axes.items():
        if not isinstance(values, list) or not values:
            raise SweepError(f"{source}: axes.\"{name}\" must be a non-empty list of values, got {values!r}")
        if name == "simulation.seed":
            raise SweepError(f"{source}: axes.\"simulation.seed\": use seeds = N or seeds = [..] instead")
        axes[name] = tuple(values)
    fixed = data.get("set", {})
    if not isinstance(fixed, dict):
        raise SweepError(f"{source}: [set] must be a table of \"dotted.name\" = value")
    both = sorted(set(fixed) & set(axes))
    if both:
        raise SweepError(f"{source}: {both} are both in [set] and [axes]: keep each name in one of them")
    if "simulation.seed" in fixed:
        raise SweepError(f"{source}: set.\"simulation.seed\": use seeds = N or seeds = [..] instead")
    transport = data.get("transport", "inprocess")
    if transport not in TRANSPORTS:
        raise SweepError(f"{source}: transport = {transport!r}: use one of {', '.join(TRANSPORTS)}")
    run_plots = data.get("run_plots", False)
    if not isinstance(run_plots, bool):
        raise SweepError(f"{source}: run_plots must be true or false, got {run_plots!r}")
    workers = data.get("workers")
    if workers is not None and (not isinstance(workers, int) or isinstance(workers, bool) or workers < 1):
        raise SweepError(f"{source}: workers must be a whole number >= 1, got {workers!r}")
    return SweepSpec(scenarios=scenarios, seeds=seeds, axes=axes, fixed=dict(fixed), transport=transport,
                     run_plots=run_plots, workers=workers, source=source)


def load_spec(path: str | Path) -> SweepSpec:
    p = Path(path)
    if not p.is_file():
        raise SweepError(f"sweep file {p}: no such file")
    return parse_spec(p.read_text(), source=str(p))


def _seeds(value: Any, source: str) -> tuple[int, ...]:
    if isinstance(value, bool):
        value = None
    if isinstance(value, int) and value >= 1:
        return tuple(range(1, value + 1))
    if isinstance(value, list) and value and all(isinstance(s, int) and not isinstance(s, bool) and s >= 0
                                                 for s in value):
        if len(set(value)) != len(value):
            raise SweepError(f"{source}: seeds {value} repeat a seed: each seed is one run")
        return tuple(value)
    raise SweepError(f"{source}: seeds must be a count >= 1 (seeds 1..N) or a list of seeds >= 0, got {value!r}")


def expand(spec: SweepSpec) -> list[RunPoint]:
    """Every run of the sweep: scenarios x axis combinations x seeds, in a fixed order (the run index)."""
    names = list(spec.axes)
    points: list[RunPoint] = []
    for scenario in spec.scenarios:
        for combo in itertools.product(*(spec.axes[n] for n in names)):
            axis_values = dict(zip(names, combo))
            for seed in spec.seeds:
                overrides = {**spec.fixed, **axis_values, "simulation.seed": seed}
                index = len(points)
                points.append(RunPoint(index=index, scenario=scenario, axis_values=axis_values, seed=seed,
                                       overrides=overrides,
                                       name=run_folder_name(index, scenario, axis_values, seed)))
    return points


def run_folder_name(index: int, scenario: str, axis_values: dict[str, Any], seed: int) -> str:
    """A readable, file-safe folder name: index, scenario, each axis' last name part and value, seed."""
    parts = [f"{index:04d}", Path(scenario).stem]
    for name, value in axis_values.items():
        parts.append(f"{name.rsplit('.', 1)[-1]}={_short(value)}")
    parts.append(f"seed{seed}")
    text = "_".join(parts)
    text = re.sub(r"[^A-Za-z0-9._=+-]+", "-", text)
    return text[:120]


def _short(value: Any) -> str:
    if isinstance(value, str):
        return Path(value).stem or value
    return json.dumps(value, separators=(",", ":"))


def set_dotted(data: dict[str, Any], name: str, value: Any) -> None:
    """Set ``a.b.0.c`` in nested dicts/lists in place; a part the data does not have is a SweepError naming it."""
    parts = name.split(".")
    node: Any = data
    for depth, part in enumerate(parts):
        last = depth == len(parts) - 1
        where = ".".join(parts[:depth + 1])
        if isinstance(node, dict):
            if part not in node:
                known = ", ".join(sorted(node)) or "(none)"
                raise SweepError(f"{name!r}: the scenario has no field {where!r}; "
                                 f"at this level it has: {known}")
            if last:
                node[part] = copy.deepcopy(value)
            else:
                node = node[part]
        elif isinstance(node, list):
            if not part.isdigit() or int(part) >= len(node):
                raise SweepError(f"{name!r}: {'.'.join(parts[:depth])} is a list of {len(node)} item(s); "
                                 f"{part!r} is not an index in it (0..{len(node) - 1})")
            if last:
                node[int(part)] = copy.deepcopy(value)
            else:
                node = node[int(part)]
        else:
            raise SweepError(f"{name!r}: {'.'.join(parts[:depth])} is a value, not a table: "
                             f"it has no field {part!r}")


def apply_overrides(base: dict[str, Any], overrides: dict[str, Any], where: str) -> dict[str, Any]:
    """A copy of the scenario data with the overrides set, validated by the scenario model (a new dict)."""
    data = copy.deepcopy(base)
    for name, value in overrides.items():
        set_dotted(data, name, value)
    try:
        return scenario_to_dict(scenario_from_dict(data, where=where))
    except ScenarioError as e:
        raise SweepError(f"{e} (overrides: {json.dumps(overrides, default=str)})") from None


def point_key(scenario_data: dict[str, Any]) -> str:
    """What a finished run must match to be skipped on a rerun: its scenario as run (transport aside)."""
    d = copy.deepcopy(scenario_data)
    d.pop("transport", None)
    return hashlib.sha256(json.dumps(d, sort_keys=True, default=str).encode()).hexdigest()[:16]
