"""A map's own SUMO material: route and additional files that SUMO loads on every run on that map.

``cosim import sumocfg`` copies a configuration's route files (vehicles, persons) and additional
files (TLS programs, vehicle types, detectors, ...) into ``sumo_nets/NAME/sumo/`` and lists them
in ``sumo_nets/NAME/sumo_material.json``. Every scenario on that map then gets them: the master
passes them to SUMO (all as ``--additional-files``, the additional files first, so the
scenario's own ``traffic.route_file`` keeps SUMO's one ``--route-files``), and the run id
hashes their bytes. Copies, not references: the map folder holds everything its runs need, and
editing the original files does not change a map's runs behind its back.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cosim.errors import CosimError

#: the record beside the net
MATERIAL_FILE = "sumo_material.json"
#: where the copies go, inside the net's folder
MATERIAL_DIR = "sumo"


class SumoMaterialError(CosimError):
    """A map's SUMO material is missing or its record is broken."""


@dataclass(frozen=True)
class SumoMaterial:
    """The files SUMO loads for a map, relative to its net's folder, and where they came from."""

    folder: Path
    route_files: tuple[str, ...] = ()
    additional_files: tuple[str, ...] = ()
    #: the configuration they came from, and what of it the run does not take (its step length, seed, ...)
    origin: dict[str, Any] = field(default_factory=dict)

    @property
    def files(self) -> list[Path]:
        """Every file, in the order SUMO loads them: additional files, then route files."""
        return [self.folder / f for f in (*self.additional_files, *self.route_files)]

    def sumo_args(self) -> list[str]:
        """SUMO's command-line options that load the material."""
        files = self.files
        return ["--additional-files", ",".join(str(f) for f in files)] if files else []

    def to_json(self) -> dict[str, Any]:
        return {"route_files": list(self.route_files), "additional_files": list(self.additional_files),
                "origin": self.origin}


def write_sumo_material(material: SumoMaterial) -> Path:
    """``sumo_material.json`` in the material's folder."""
    path = material.folder / MATERIAL_FILE
    path.write_text(json.dumps(material.to_json(), indent=1))
    return path


def load_sumo_material(net_file: str | Path | None) -> SumoMaterial | None:
    """The SUMO material recorded beside ``net_file`` (None when the map has none); every file must exist."""
    if net_file is None:
        return None
    folder = Path(net_file).parent
    record = folder / MATERIAL_FILE
    if not record.is_file():
        return None
    try:
        data = json.loads(record.read_text())
        material = SumoMaterial(folder, tuple(str(f) for f in data.get("route_files", [])),
                                tuple(str(f) for f in data.get("additional_files", [])),
                                dict(data.get("origin", {})))
    except (ValueError, TypeError, AttributeError) as e:
        raise SumoMaterialError(f"{record}: not a readable SUMO material record ({e}); re-import the map with "
                                "`cosim import sumocfg FILE.sumocfg --name NAME --force`") from e
    for f in material.files:
        if not f.is_file():
            raise SumoMaterialError(f"{record} lists {f}, which is not there: re-import the map with "
                                    "`cosim import sumocfg FILE.sumocfg --name NAME --force`")
    return material
