"""The staged build every map import shares (``cosim import osm`` and ``cosim import drawing``).

An import named NAME writes ``<root>/sumo_nets/NAME`` (the net, its netconvert log and
``import.json``) and ``<root>/maps/NAME`` (the grid). Both are built aside in a temporary folder
inside the nets folder and moved into place only when everything succeeded, so a failure leaves
the old map and net as they were. Here: the name check, the targets, the temporary build folder,
the lint record and the atomic publish.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import tempfile
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

from cosim import paths
from cosim.errors import CosimError
from cosim.world.grid import OccupancyGrid
from cosim.world.net_quality import NetLint, lint_net


#: a map name: a folder name and a netconvert-safe file stem (``:`` breaks netconvert's option parsing)
IMPORT_NAME = re.compile(r"[A-Za-z0-9_-]+")


def check_import_name(name: str, error: type[CosimError] = CosimError) -> None:
    """Refuse a map name that is not a plain folder name: ASCII letters, digits, - or _ only (raised as ``error``)."""
    if not IMPORT_NAME.fullmatch(name):
        raise error(f"--name {name!r}: use a plain folder name (letters, digits, - or _)")


@dataclass(frozen=True)
class ImportTargets:
    """Where the import named ``name`` ends up: ``nets_dir/NAME`` and ``maps_dir/NAME``."""

    name: str
    nets_dir: Path
    maps_dir: Path

    @classmethod
    def under(cls, name: str, out_root: str | Path | None = None, *, maps_dir: str | Path | None = None,
              nets_dir: str | Path | None = None, error: type[CosimError] = CosimError) -> ImportTargets:
        """Targets below ``out_root`` (default: the project root), ``maps_dir`` / ``nets_dir`` overriding
        its two folders; the name is checked first."""
        check_import_name(name, error)
        root = Path(out_root) if out_root is not None else paths.PROJECT_ROOT
        return cls(name, Path(nets_dir) if nets_dir is not None else root / "sumo_nets",
                   Path(maps_dir) if maps_dir is not None else root / "maps")

    @property
    def net_dir(self) -> Path:
        return self.nets_dir / self.name

    @property
    def map_dir(self) -> Path:
        return self.maps_dir / self.name

    @property
    def net_file(self) -> Path:
        return self.net_dir / f"{self.name}.net.xml"


@dataclass(frozen=True)
class StagedBuild:
    """The temporary build folder of one import: ``net/`` and ``map/``, published together at the end."""

    targets: ImportTargets
    folder: Path

    @property
    def net_dir(self) -> Path:
        return self.folder / "net"

    @property
    def map_dir(self) -> Path:
        return self.folder / "map"

    @property
    def net_file(self) -> Path:
        return self.net_dir / f"{self.targets.name}.net.xml"

    def write_netconvert_log(self, log: str) -> None:
        (self.net_dir / "netconvert.log").write_text(log)

    def write_record(self, record: dict[str, Any]) -> None:
        """``import.json`` beside the net: where it came from and its figures."""
        (self.net_dir / "import.json").write_text(json.dumps(record, indent=1))

    def publish(self, map_in_place: bool = False) -> None:
        """Move the built net, then the built map into place.

        ``map_in_place``: the import's source lives in the target map folder, so the grid files are
        replaced one by one there and the rest of the folder (the source) is kept.
        """
        copy_tree_atomic(self.net_dir, self.targets.net_dir)
        if map_in_place:
            for f in self.map_dir.iterdir():
                os.replace(f, self.targets.map_dir / f.name)
        else:
            copy_tree_atomic(self.map_dir, self.targets.map_dir)


@contextmanager
def staged_build(targets: ImportTargets) -> Iterator[StagedBuild]:
    """A temporary build folder inside the nets folder (the publish is then a rename), removed afterwards."""
    targets.nets_dir.mkdir(parents=True, exist_ok=True)
    targets.maps_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f".import-{targets.name}-", dir=targets.nets_dir) as tmp:
        build = StagedBuild(targets, Path(tmp))
        build.net_dir.mkdir()
        build.map_dir.mkdir()
        yield build


def record_lint(grid: OccupancyGrid, net, lanes_widened: int | None = None, widened_to_m: float = 0.0) -> NetLint:
    """Lint the net and keep its figures in the grid's ``source`` (key "lint").

    ``lanes_widened``: how many car lanes the import widened (to ``widened_to_m``), None when it does not widen.
    """
    lint = lint_net(net)
    lint.lanes_widened, lint.widened_to_m = lanes_widened, widened_to_m
    grid.source["lint"] = lint.to_json()
    return lint


def copy_tree_atomic(src: Path, dst: Path) -> None:
    """Replace folder ``dst`` by ``src`` (a finished build) in one rename where possible."""
    dst = Path(dst)
    dst.parent.mkdir(parents=True, exist_ok=True)
    old = None
    if dst.exists():
        old = dst.with_name(f".{dst.name}.old")
        if old.exists():
            shutil.rmtree(old)
        os.replace(dst, old)
    shutil.move(str(src), str(dst))
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
