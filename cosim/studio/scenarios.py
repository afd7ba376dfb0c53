"""The scenario editor's server side: the form's schema from the scenario dataclasses, validation with the
CLI's own error text, checkpoint snapping (the lanes planner's), planning on demand, and saving the TOML.

The scenario is read through :mod:`cosim.scenario`'s public API only (the dataclasses, ``scenario_from_dict``,
``scenario_to_dict``), so new fields appear in the form by themselves.
"""

from __future__ import annotations

import dataclasses
import math
import re
import tomllib
import typing
from pathlib import Path
from typing import Any

import numpy as np

from cosim.scenario import Scenario, ScenarioError, scenario_from_dict, scenario_to_dict
from cosim.studio.confine import DataRoots, PathRefused, check_name

#: sections edited on the map (drawn there), not in the form
MAP_EDITED = {"route.checkpoints", "events.pedestrians", "events.kidnap", "events.gps_breakup_zones",
              "events.wet_road"}
#: "  section.field: message" lines of a ScenarioError
_ERROR_LINE = re.compile(r"^\s+([\w.]+): (.*)$")


def _kind(tp: Any) -> dict[str, Any]:
    """How the form edits a field of this type: number, integer, boolean, text, choice, or JSON."""
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin is typing.Literal:
        return {"kind": "choice", "choices": list(args)}
    if origin in (typing.Union, getattr(__import__("types"), "UnionType", None)):
        non_none = [a for a in args if a is not type(None)]
        lits = [a for a in non_none if typing.get_origin(a) is typing.Literal]
        if len(non_none) == 1:
            return {**_kind(non_none[0]), "optional": True}
        if lits and len(non_none) == 2:  # e.g. float | Literal["auto"]
            other = next(a for a in non_none if a not in lits)
            return {**_kind(other), "also": list(typing.get_args(lits[0]))}
        return {"kind": "json"}
    if tp is bool:
        return {"kind": "boolean"}
    if tp is int:
        return {"kind": "integer"}
    if tp is float:
        return {"kind": "number"}
    if tp is str:
        return {"kind": "text"}
    return {"kind": "json"}


def _describe(cls: type, defaults: dict[str, Any], prefix: str) -> list[dict[str, Any]]:
    hints = typing.get_type_hints(cls)
    out: list[dict[str, Any]] = []
    for f in dataclasses.fields(cls):
        name = f"{prefix}{f.name}"
        tp = hints[f.name]
        if dataclasses.is_dataclass(tp):
            out.append({"name": name, "kind": "section", "doc": (tp.__doc__ or "").strip().split("\n")[0],
                        "fields": _describe(tp, defaults[f.name], name + ".")})
            continue
        entry = {"name": name, "default": _json_safe(defaults[f.name]), **_kind(tp)}
        if name in MAP_EDITED:
            entry["on_map"] = True
        out.append(entry)
    return out


def _json_safe(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return "inf" if v > 0 else "-inf"
    if isinstance(v, (list, tuple)):
        return [_json_safe(x) for x in v]
    if isinstance(v, dict):
        return {k: _json_safe(x) for k, x in v.items()}
    return v


def schema() -> list[dict[str, Any]]:
    """The scenario's fields, section by section, with their defaults (the dataclasses' own)."""
    return _describe(Scenario, scenario_to_dict(Scenario()), "")


def _from_json_safe(data: Any) -> Any:
    if isinstance(data, dict):
        return {k: _from_json_safe(v) for k, v in data.items()}
    if isinstance(data, list):
        return [_from_json_safe(v) for v in data]
    if data in ("inf", "-inf"):
        return float(data)
    return data


def validate(data: dict[str, Any], where: str) -> dict[str, Any]:
    """{"ok", "text" (the CLI's message), "fields": {name: message}} of a scenario as the form holds it."""
    try:
        scenario_from_dict(_from_json_safe(data), where=where)
    except ScenarioError as e:
        text = str(e)
        fields = {}
        for line in text.splitlines()[1:]:
            m = _ERROR_LINE.match(line)
            if m:
                fields[m.group(1)] = m.group(2)
        return {"ok": False, "text": text, "fields": fields}
    return {"ok": True, "text": "", "fields": {}}


def load(roots: DataRoots, rel: str) -> dict[str, Any]:
    p = roots.resolve(rel)
    if not p.is_file():
        raise PathRefused(f"scenario {rel!r}: no such file")
    try:
        return _json_safe(tomllib.loads(p.read_text()))
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(f"{rel}: not valid TOML: {e}") from None


def list_scenarios(roots: DataRoots) -> list[str]:
    base = roots.folder("scenarios")
    return sorted(roots.relative(p) for p in base.glob("*.toml")) if base.is_dir() else []


def _scenario(roots: DataRoots, data: dict[str, Any]) -> tuple[Scenario, Path]:
    """The validated scenario (a ScenarioError with the CLI's text otherwise) and the folder it lives in."""
    folder = roots.folder("scenarios")
    return scenario_from_dict(_from_json_safe(data), where="the studio's scenario"), folder


def map_ref(roots: DataRoots, rel_map: str) -> str:
    """The scenario's ``map`` value for a map folder: its name when it is the project's, else a path relative
    to scenarios/ (a studio started with --root elsewhere)."""
    import os

    from cosim import paths

    d = roots.resolve(rel_map)
    if d.parent.resolve() == paths.MAPS_DIR.resolve():
        return d.name
    return os.path.relpath(d, roots.folder("scenarios"))


def snap(roots: DataRoots, data: dict[str, Any], xy: list[float], heading_deg: float | None) -> dict[str, Any]:
    """A clicked point onto the car lane the lanes planner would snap it to (LaneGraph.snap); unchanged on a map
    without a net. The planner's own message when no lane is near."""
    from cosim.guidance.lane_route import LaneRouteError
    from cosim.guidance.lanes_mode import lane_graph
    from cosim.scenario import resolve_net_file

    sc, folder = _scenario(roots, data)
    net = resolve_net_file(sc, folder)
    if net is None:
        return {"xy": xy, "snapped": False}
    lanes = _cached_lanes(net)
    radius = sc.vehicle.wheelbase_m / math.tan(sc.vehicle.max_steer_rad)
    g = lane_graph(lanes, radius)
    try:
        s = g.snap(0, np.asarray(xy, float), None if heading_deg is None else math.radians(heading_deg))
    except LaneRouteError as e:
        return {"xy": xy, "snapped": False, "error": str(e)}
    return {"xy": [round(float(s.xy[0]), 3), round(float(s.xy[1]), 3)], "snapped": True,
            "heading_deg": round(math.degrees(s.heading_rad), 2), "lane": lanes.lane_ids[s.lane],
            "distance_m": round(s.distance_m, 3)}


_LANES: dict[str, tuple[float, Any]] = {}


def _cached_lanes(net: Path):
    from cosim.world.lane_network import load_lane_network

    key, stamp = str(net), net.stat().st_mtime
    hit = _LANES.get(key)
    if hit is None or hit[0] != stamp:
        _LANES.clear()
        hit = _LANES[key] = (stamp, load_lane_network(net))
    return hit[1]


def plan(roots: DataRoots, data: dict[str, Any]) -> dict[str, Any]:
    """Plan the scenario as `cosim plan --json` does: the figures, the table, the path with its predicted speed."""
    from cosim.report.plan_plot import plan_scenario, plan_table

    sc, folder = _scenario(roots, data)
    grid, result = plan_scenario(sc, folder)
    figures = result.metrics.to_json()
    path = result.path
    step = max(1, int(round(0.25 / max(path.sample_spacing_m, 1e-6))))
    v = path.v_hat if path.v_hat is not None else np.ones(len(path))
    return {"figures": _json_safe(figures), "mode": result.mode, "warnings": list(result.warnings),
            "table": plan_table(figures, f"plan {sc.name} on {grid.name} ({result.mode} mode, {sc.planner.loss} loss, "
                                         f"{len(path.checkpoints_xy) if path.checkpoints_xy is not None else 0} "
                                         "checkpoints)"),
            "xy": np.round(path.xy[::step], 3).tolist(),
            "speed_kmh": np.round(np.asarray(v)[::step] * sc.vehicle.max_speed_kmh, 2).tolist(),
            "max_speed_kmh": sc.vehicle.max_speed_kmh}


def save(roots: DataRoots, name: str, data: dict[str, Any]) -> dict[str, Any]:
    """Validate and write scenarios/NAME.toml; the file's request path."""
    import tomli_w

    check_name(name, "scenario name")
    data = _from_json_safe(data)
    scenario_from_dict(data, where=f"scenarios/{name}.toml")
    path = roots.folder("scenarios") / f"{name}.toml"
    path.parent.mkdir(parents=True, exist_ok=True)
    text = "# written by cosim studio\n" + tomli_w.dumps(_drop_none(data))
    tomllib.loads(text)
    path.write_text(text)
    return {"path": roots.relative(path)}


def _drop_none(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _drop_none(x) for k, x in value.items() if x is not None and x != {}}
    if isinstance(value, list):
        return [_drop_none(x) for x in value]
    return value
