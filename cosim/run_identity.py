"""A run's identity: the hash of everything that determines its numbers, and the versions that shape them.

Two runs with the same id give the same log.csv (in any transport: the
transport and real-time pacing are left out of the hash). Imports only the
scenario model, so the loop and the report can both use it.
"""

from __future__ import annotations

import hashlib
import json
import sys
from importlib import metadata
from pathlib import Path
from typing import Sequence

from cosim.scenario import Scenario, resolve_map_dir, resolve_net_file, scenario_to_dict
from cosim.vehicle import resolve_fmu_path
from cosim.world.sumo_material import load_sumo_material

#: the distributions whose versions shape a run's numbers
VERSIONED_DISTRIBUTIONS = ("gnc-cosim", "numpy", "scipy", "fmpy", "eclipse-sumo", "libsumo", "eclipse-zenoh",
                           "msgpack", "numba", "filterpy")


def _file_digest(h, path: Path | None) -> None:
    """Feed a file's bytes to the hash ``h`` (a marker when there is no such file)."""
    if path is None or not Path(path).is_file():
        h.update(b"<none>")
        return
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)


def package_versions() -> dict[str, str]:
    """Versions of what shapes a run's numbers (for the run id and the summary)."""
    out = {"python": sys.version.split()[0]}
    for dist in VERSIONED_DISTRIBUTIONS:
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "-"
    return out


def compute_run_id(sc: Scenario, map_dir: Path, net_file: Path | None, fmu_file: Path | None,
                   versions: dict[str, str] | None = None, sumo_files: Sequence[Path] = ()) -> str:
    """Hash of what determines the run's numbers: scenario (transport aside), map, net, FMU, seed, versions.

    ``versions``: :func:`package_versions`, when the caller has them already. ``sumo_files``: the
    map's SUMO material (route and additional files) that SUMO loads, in load order.
    """
    h = hashlib.sha256()
    d = scenario_to_dict(sc)
    d.pop("transport", None)
    d.get("simulation", {}).pop("real_time", None)
    h.update(json.dumps(d, sort_keys=True).encode())
    for name in ("grid.json", "grid.png", "zones.png"):
        _file_digest(h, map_dir / name)
    _file_digest(h, net_file)
    _file_digest(h, fmu_file)
    for f in sumo_files:  # none on most maps: their ids stay as they were
        h.update(Path(f).name.encode())
        _file_digest(h, f)
    h.update(str(sc.simulation.seed).encode())
    h.update(json.dumps(package_versions() if versions is None else versions, sort_keys=True).encode())
    return h.hexdigest()[:16]


def run_id_for(sc: Scenario, scenario_dir: Path | None, versions: dict[str, str] | None = None) -> str:
    """The id a run of ``sc`` will get, before it runs (its map, net, FMU, SUMO material and route resolved
    as the master does)."""
    if not sc.route.resolved:
        from cosim.report.scenario_check import resolve_scenario_route
        sc = resolve_scenario_route(sc, scenario_dir)
    net_file = resolve_net_file(sc, scenario_dir)
    material = load_sumo_material(net_file)
    return compute_run_id(sc, resolve_map_dir(sc, scenario_dir), net_file,
                          resolve_fmu_path(sc.vehicle.fmu, sc.vehicle.fmi_version, scenario_dir), versions,
                          material.files if material is not None else ())
