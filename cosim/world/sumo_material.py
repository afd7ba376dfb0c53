"""A map's own SUMO material: route and additional files that SUMO loads on every run on that map.

``cosim import sumocfg`` copies a configuration's route files (vehicles, persons) and additional
files (TLS programs, vehicle types, detectors, ...) into ``sumo_nets/NAME/sumo/`` and lists them
in ``sumo_nets/NAME/sumo_material.json``. Every scenario on that map then gets them: the master
passes them to SUMO (all as ``--additional-files``, the additional files first, so the
scenario's own ``traffic.route_file`` keeps SUMO's one ``--route-files``), and the run id
hashes their bytes. Copies, not references: the map folder holds everything its runs need, and
editing the original files does not change a map's runs behind its back.

:func:`load_sumo_material` is the one check of a map's material: ``cosim run`` calls it when it
loads the world and ``cosim check`` calls it too, so what the check accepts SUMO can load (the
record readable, every file there and well-formed XML). :func:`sumo_object_ids` gives the ids
the files take, so the ids a run makes up for its own traffic stay clear of them.
"""

from __future__ import annotations

import json
import xml.sax
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

from cosim.errors import CosimError
from cosim.world.sumocfg import SumoConfigError, check_xml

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


#: the elements of route and additional files whose ids name a vehicle, person, container or route in SUMO
ID_ELEMENTS = frozenset({"vehicle", "trip", "flow", "person", "personFlow", "container", "containerFlow", "route"})


class _IdReader(xml.sax.ContentHandler):
    def __init__(self) -> None:
        super().__init__()
        self.ids: set[str] = set()

    def startElement(self, name, attrs) -> None:  # noqa: N802 (SAX's name)
        if name in ID_ELEMENTS and "id" in attrs:
            self.ids.add(attrs["id"])


#: ids per file already read in this process: (resolved path, size, mtime) -> ids
_IDS_READ: dict[tuple[str, int, int], frozenset[str]] = {}


def sumo_object_ids(files: Iterable[str | Path], what: str = "SUMO file") -> frozenset[str]:
    """Every vehicle, trip, flow, person, container and route id in ``files`` (SumoConfigError naming a file,
    as ``what``, that is missing or not well-formed XML). A file is parsed once per process while it does
    not change (its size and time are in the key)."""
    ids: set[str] = set()
    for f in files:
        p = Path(f)
        if not p.is_file():
            check_xml(p, what)  # says it is not there
        st = p.stat()
        key = (str(p.resolve()), st.st_size, st.st_mtime_ns)
        if key not in _IDS_READ:
            reader = _IdReader()
            check_xml(p, what, reader)
            if len(_IDS_READ) >= 64:
                _IDS_READ.clear()
            _IDS_READ[key] = frozenset(reader.ids)
        ids |= _IDS_READ[key]
    return frozenset(ids)


def reimport_hint(material: SumoMaterial) -> str:
    """The command that rebuilds a map's material from its configuration."""
    config = material.origin.get("config") or "FILE.sumocfg"
    return f"`cosim import sumocfg {config} --name {material.folder.name} --force`"


def load_sumo_material(net_file: str | Path | None) -> SumoMaterial | None:
    """The SUMO material recorded beside ``net_file`` (None when the map has none).

    Every file must exist and be well-formed XML: a SumoMaterialError names the record, the file and
    the fix. ``cosim run`` (loading the world) and ``cosim check`` both call this, and nothing else
    decides whether a map's material loads.
    """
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
                                f"`cosim import sumocfg FILE.sumocfg --name {folder.name} --force`") from e
    kinds = [("additional file", f) for f in material.additional_files] + [("route file", f) for f in material.route_files]
    for kind, name in kinds:
        f = folder / name
        if not f.is_file():
            raise SumoMaterialError(f"{record} lists the {kind} {f}, which is not there: re-import the map with "
                                    f"{reimport_hint(material)}")
        try:
            sumo_object_ids([f], f"{kind} of map {folder.name!r} (listed in {record})")
        except SumoConfigError as e:
            raise SumoMaterialError(f"{e}, or re-import the map with {reimport_hint(material)}") from None
    return material
