"""Vehicle: loading, checking and stepping an FMI Co-Simulation FMU with fmpy.

    from cosim.vehicle import ensure_fmu, open_fmu, open_vehicle
    with open_vehicle(scenario.vehicle, x0, y0, theta0, scenario_dir=dir) as car:
        state = car.step(v_cmd, steer_rate_cmd, mu, dt)
    with open_fmu(ensure_fmu("vehicle", 3), parameters={"x0": 0.0, "y0": 0.0, "theta0": 0.0}) as car:
        ...  # an Fmi3VehicleFMU: open_fmu picks the class for the FMU's FMI version
"""

from __future__ import annotations

from pathlib import Path

from cosim import paths
from cosim.vehicle.build import MODELS, build_all, build_fmu, ensure_fmu, fmu_path, is_stale
from cosim.vehicle.errors import FmuCallError, FmuFileError, FmuInterfaceError, VehicleFmuError
from cosim.vehicle.fmu import Fmi2VehicleFMU, Fmi3VehicleFMU, VehicleFMU, fmu_class, inspect_fmu, open_fmu
from cosim.vehicle.interface import INTERFACE, ResolvedInterface, resolve_interface

__all__ = [
    "VehicleFMU", "Fmi2VehicleFMU", "Fmi3VehicleFMU", "open_fmu", "fmu_class", "ensure_fmu", "open_vehicle",
    "check_vehicle", "resolve_fmu_path", "vehicle_parameters",
    "build_fmu", "build_all", "fmu_path", "MODELS", "inspect_fmu", "resolve_interface", "INTERFACE",
    "ResolvedInterface", "VehicleFmuError", "FmuFileError", "FmuInterfaceError", "FmuCallError",
]

BUILTIN = "builtin"


def builtin_model(fmu: str) -> str | None:
    """The fmu/ model a ``vehicle.fmu`` value names ("builtin" -> "vehicle"), or None for a path."""
    if fmu == BUILTIN or fmu.startswith(BUILTIN + ":"):
        return fmu.partition(":")[2] or "vehicle"
    return None


def resolve_fmu_path(fmu: str, fmi_version: int = 2, scenario_dir: Path | None = None) -> Path:
    """The FMU a scenario's ``vehicle.fmu`` names, building built-in ones when missing or stale.

    ``"builtin"`` is our simple car; ``"builtin:<model>"`` another model of fmu/ (e.g.
    ``builtin:dynamic_bicycle``); anything else is a path, relative to the scenario's folder
    (a path to one of fmu/build/'s FMUs is built on demand too).
    """
    model = builtin_model(fmu)
    if model is not None:
        return ensure_fmu(model, fmi_version)
    p = Path(fmu).expanduser()
    if not p.is_absolute() and scenario_dir is not None:
        p = Path(scenario_dir) / p
    built_in = _built_in_target(p)
    return ensure_fmu(*built_in) if built_in else p


def _built_in_target(p: Path) -> tuple[str, int] | None:
    """(model, version) when `p` is one of our fmu/build/ outputs (built on demand like "builtin")."""
    target = p.resolve()
    for model in MODELS:
        for version in (2, 3):
            if target == fmu_path(model, version).resolve():
                return model, version
    return None


def vehicle_parameters(vehicle, x0: float, y0: float, theta0: float) -> dict[str, float]:
    """Our FMU parameters (DESIGN names, SI) from a scenario's VehicleConfig and the start pose."""
    return {
        "x0": float(x0), "y0": float(y0), "theta0": float(theta0),
        "energy0": vehicle.energy_J,
        "L": vehicle.wheelbase_m,
        "mass": vehicle.mass_kg,
        "P0": vehicle.idle_power_W,
        "a_max": vehicle.max_accel_mps2,
        "v_max": vehicle.max_speed_mps,
        "phi_max": vehicle.max_steer_rad,
        "steer_rate_max": vehicle.max_steer_rate_radps,
    }


def open_vehicle(vehicle, x0: float, y0: float, theta0: float, *, scenario_dir: Path | None = None,
                 instance_name: str = "ego", logging_on: bool = False) -> VehicleFMU:
    """Open, check and initialise the scenario's vehicle FMU at the start pose (rear axle, world frame)."""
    path = resolve_fmu_path(vehicle.fmu, vehicle.fmi_version, scenario_dir)
    return open_fmu(path, variables=vehicle.variables, parameters=vehicle_parameters(vehicle, x0, y0, theta0),
                    fmu_parameters=vehicle.parameters, instance_name=instance_name, logging_on=logging_on,
                    pose_offset_m=vehicle.pose_offset_m)


def check_vehicle(vehicle, scenario_dir: Path | None = None, *, build: bool = False) -> str:
    """Check a scenario's vehicle before running it: the FMU file and its variables through the map.

    A built-in model that is not built (or stale) is checked against its modelDescription source in
    fmu/<model>/ unless ``build`` is true. Returns a one-line description; raises VehicleFmuError.
    """
    from fmpy import read_model_description

    model = builtin_model(vehicle.fmu)
    if model is not None:
        target = (model, vehicle.fmi_version)
    else:
        p = Path(vehicle.fmu).expanduser()
        target = _built_in_target(p if p.is_absolute() or scenario_dir is None else Path(scenario_dir) / p)
    if target is not None and not build:
        fmu_path(*target)  # validates the model name
        if is_stale(*target):
            xml = paths.FMU_DIR / target[0] / f"FMI{target[1]}.xml"
            md = read_model_description(str(xml), validate=False)
            resolve_interface(md, vehicle.variables, vehicle.parameters, where=f"vehicle {vehicle.fmu}")
            return f"{vehicle.fmu} (FMI {target[1]}): interface ok; not built yet (`cosim build-fmu`)"
    path = resolve_fmu_path(vehicle.fmu, vehicle.fmi_version, scenario_dir)
    md = inspect_fmu(path)
    resolve_interface(md, vehicle.variables, vehicle.parameters, where=f"vehicle FMU {path}")
    return f"{path} (FMI {md.fmiVersion} Co-Simulation, {md.modelName}): interface ok"
