"""The vehicle FMU interface of DESIGN (by our names), and its check against an FMU's variables.

A swapped FMU may name things differently; the scenario's ``[vehicle.variables]``
maps our names to its names. Mapping an optional variable to ``""`` says the FMU
has no such variable (an optional output then reads 0; an optional parameter is
not set). Everything is checked before tick 0.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal

from cosim.vehicle.errors import FmuInterfaceError


@dataclass(frozen=True)
class InterfaceVariable:
    name: str
    causality: Literal["input", "output", "parameter"]
    unit: str
    meaning: str
    optional: bool = False


INPUTS: tuple[InterfaceVariable, ...] = (
    InterfaceVariable("v_cmd", "input", "m/s", "requested speed"),
    InterfaceVariable("steer_rate_cmd", "input", "rad/s", "requested steering-angle rate"),
    InterfaceVariable("mu", "input", "1", "road friction (0.7 dry, 0.5 wet)"),
)
OUTPUTS: tuple[InterfaceVariable, ...] = (
    # rear axle, or the point vehicle.pose_offset_m ahead of it (the adapter converts)
    InterfaceVariable("x", "output", "m", "rear-axle x, world frame"),
    InterfaceVariable("y", "output", "m", "rear-axle y, world frame"),
    InterfaceVariable("theta", "output", "rad", "heading"),
    InterfaceVariable("phi", "output", "rad", "steering angle", optional=True),
    InterfaceVariable("v", "output", "m/s", "speed"),
    InterfaceVariable("a", "output", "m/s2", "acceleration", optional=True),
    InterfaceVariable("energy", "output", "J", "energy left in the battery"),
    InterfaceVariable("power", "output", "W", "power drawn", optional=True),
)
PARAMETERS: tuple[InterfaceVariable, ...] = (
    InterfaceVariable("x0", "parameter", "m", "initial rear-axle x"),
    InterfaceVariable("y0", "parameter", "m", "initial rear-axle y"),
    InterfaceVariable("theta0", "parameter", "rad", "initial heading"),
    InterfaceVariable("energy0", "parameter", "J", "initial battery energy", optional=True),
    InterfaceVariable("L", "parameter", "m", "wheelbase", optional=True),
    InterfaceVariable("mass", "parameter", "kg", "mass", optional=True),
    InterfaceVariable("P0", "parameter", "W", "idle power", optional=True),
    InterfaceVariable("a_max", "parameter", "m/s2", "maximum acceleration", optional=True),
    InterfaceVariable("v_max", "parameter", "m/s", "maximum speed", optional=True),
    InterfaceVariable("phi_max", "parameter", "rad", "steering-angle limit", optional=True),
    InterfaceVariable("steer_rate_max", "parameter", "rad/s", "steering-rate limit", optional=True),
)
INTERFACE: dict[str, InterfaceVariable] = {v.name: v for v in INPUTS + OUTPUTS + PARAMETERS}


def point_ahead(x: float, y: float, theta: float, offset_m: float) -> tuple[float, float]:
    """The point ``offset_m`` ahead of (x, y) along the heading theta (behind when negative).

    A swapped FMU's pose may be another body point than our rear axle (its centre of gravity, say):
    the scenario's ``vehicle.pose_offset_m`` says how far ahead of the rear axle it is, and the
    adapter moves the start pose there and the FMU's pose back by it.
    """
    return x + offset_m * math.cos(theta), y + offset_m * math.sin(theta)

#: FMI type names that hold a double
_REAL_TYPES = {2: ("Real",), 3: ("Float64",)}


@dataclass(frozen=True)
class ResolvedInterface:
    """Value references of our variables in one FMU (None = the FMU has no such optional variable)."""

    fmi_version: int
    input_vrs: tuple[int, ...]                 # in the order of INPUTS
    output_vrs: tuple[int | None, ...]         # in the order of OUTPUTS
    parameter_vrs: dict[str, int | None]       # our parameter name -> vr
    extra_parameter_vrs: dict[str, int] = field(default_factory=dict)  # FMU name -> vr (vehicle.parameters)
    fmu_names: dict[str, str] = field(default_factory=dict)            # our name -> FMU name ("" = absent)


def _hint(name: str) -> str:
    return (f'map it in the scenario with [vehicle.variables] {name} = "<the FMU\'s name>"'
            + (f', or {name} = "" if the FMU has none' if INTERFACE[name].optional else ""))


def resolve_interface(model_description, variables: Mapping[str, str] | None = None,
                      extra_parameters: Mapping[str, float] | None = None,
                      where: str = "vehicle FMU") -> ResolvedInterface:
    """Check an FMU's variables (fmpy ModelDescription) against our interface through the map."""
    variables = dict(variables or {})
    unknown = sorted(set(variables) - set(INTERFACE))
    if unknown:
        raise FmuInterfaceError(
            f"{where}: [vehicle.variables] maps unknown name(s) {', '.join(map(repr, unknown))}; "
            f"the keys are our names: {', '.join(INTERFACE)}")
    version = int(str(model_description.fmiVersion).split(".")[0])
    real_types = _REAL_TYPES.get(version, ("Real", "Float64"))
    by_name = {v.name: v for v in model_description.modelVariables}
    problems: list[str] = []
    vrs: dict[str, int | None] = {}
    names: dict[str, str] = {}

    for ours in INTERFACE.values():
        theirs = variables.get(ours.name, ours.name)
        names[ours.name] = theirs
        if theirs == "":
            if not ours.optional:
                problems.append(f"{ours.name} ({ours.meaning}) is required and cannot be mapped to \"\"")
            vrs[ours.name] = None
            continue
        mapped = f"{theirs!r} (our {ours.name!r})" if theirs != ours.name else repr(theirs)
        var = by_name.get(theirs)
        if var is None:
            same_role = [v.name for v in model_description.modelVariables if v.causality == ours.causality]
            close = difflib.get_close_matches(theirs, same_role, n=3, cutoff=0.5)
            problems.append(f"has no variable {mapped}, the {ours.causality} '{ours.meaning}' [{ours.unit}]; "
                            + _hint(ours.name)
                            + (f" (its {ours.causality}s like it: {', '.join(map(repr, close))})" if close else ""))
            continue
        if var.type not in real_types:
            problems.append(f"variable {mapped} is of type {var.type}, must be {' or '.join(real_types)}")
            continue
        if var.causality != ours.causality:
            problems.append(f"variable {mapped} has causality {var.causality!r}, must be {ours.causality!r}; "
                            + _hint(ours.name))
            continue
        if ours.causality == "parameter" and var.variability not in ("fixed", "tunable"):
            problems.append(f"parameter {mapped} has variability {var.variability!r}, must be fixed or tunable")
            continue
        vrs[ours.name] = int(var.valueReference)

    extra_vrs: dict[str, int] = {}
    for theirs in (extra_parameters or {}):
        var = by_name.get(theirs)
        if var is None:
            problems.append(f"[vehicle.parameters] names {theirs!r}, which is not a variable of the FMU")
        elif var.type not in real_types or var.causality != "parameter" or var.variability not in ("fixed", "tunable"):
            problems.append(f"[vehicle.parameters] {theirs!r} is not a real parameter of the FMU "
                            f"(type {var.type}, causality {var.causality}, variability {var.variability})")
        else:
            extra_vrs[theirs] = int(var.valueReference)

    if problems:
        raise FmuInterfaceError(f"{where}: interface check failed:\n  " + "\n  ".join(problems))
    return ResolvedInterface(
        fmi_version=version,
        input_vrs=tuple(vrs[v.name] for v in INPUTS),  # type: ignore[misc]
        output_vrs=tuple(vrs[v.name] for v in OUTPUTS),
        parameter_vrs={v.name: vrs[v.name] for v in PARAMETERS},
        extra_parameter_vrs=extra_vrs,
        fmu_names=names,
    )
