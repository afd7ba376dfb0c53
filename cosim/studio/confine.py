"""Which files the studio may touch: the data folders under the root, and folders named on the command line.

Pure path logic (no I/O beyond resolving symlinks): a request names a file as ``ROOT_NAME/relative/path``
(e.g. ``maps/campus/map.png``); anything that resolves outside its folder (``..``, an absolute path, a
symlink that leads out) is refused with :class:`PathRefused`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath

from cosim.errors import CosimError

#: the project's data folders, relative to the root
DATA_FOLDERS = ("maps", "sumo_nets", "scenarios", "runs", "fmu/build")


class PathRefused(CosimError):
    """A path outside every folder the studio may use (or a malformed one)."""


@dataclass
class DataRoots:
    """The folders the studio may read and write, by the name requests use for them."""

    root: Path
    extra: list[Path] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.root = Path(self.root).resolve()
        self.folders: dict[str, Path] = {name: (self.root / name).resolve() for name in DATA_FOLDERS}
        for p in self.extra:
            p = Path(p).resolve()
            if not p.is_dir():
                raise PathRefused(f"--dir {p}: no such folder")
            key = f"extra/{p.name}"
            n = 2
            while key in self.folders:
                key, n = f"extra/{p.name}-{n}", n + 1
            self.folders[key] = p

    def folder(self, name: str) -> Path:
        try:
            return self.folders[name]
        except KeyError:
            raise PathRefused(f"{name!r} is not one of the studio's folders ({', '.join(self.folders)})") from None

    def resolve(self, rel: str) -> Path:
        """``FOLDER/sub/path`` -> the absolute path inside that folder; PathRefused for anything leading out."""
        if not isinstance(rel, str) or not rel or "\x00" in rel or "\\" in rel:
            raise PathRefused(f"path {rel!r}: give a path like maps/NAME/map.png")
        pure = PurePosixPath(rel)
        if pure.is_absolute() or ".." in pure.parts:
            raise PathRefused(f"path {rel!r}: absolute paths and '..' are refused; give a path inside "
                              f"{', '.join(self.folders)}")
        parts = pure.parts
        for name in sorted(self.folders, key=lambda k: -len(PurePosixPath(k).parts)):
            n = len(PurePosixPath(name).parts)
            if tuple(parts[:n]) == PurePosixPath(name).parts:
                base = self.folders[name]
                target = (base.joinpath(*parts[n:])).resolve()
                if target != base and base not in target.parents:
                    raise PathRefused(f"path {rel!r} leads outside {name}/ (a symlink?): refused")
                return target
        raise PathRefused(f"path {rel!r} is outside the studio's folders ({', '.join(self.folders)})")

    def relative(self, path: Path) -> str:
        """The request name of a path inside one of the folders (PathRefused otherwise)."""
        path = Path(path).resolve()
        for name, base in sorted(self.folders.items(), key=lambda kv: -len(str(kv[1]))):
            if path == base or base in path.parents:
                rest = path.relative_to(base).as_posix()
                return name if rest == "." else f"{name}/{rest}"
        raise PathRefused(f"{path} is outside the studio's folders")


def check_name(name: str, what: str = "name") -> str:
    """A map or scenario name: letters, digits, '_', '-', '.' (not leading), at most 64 characters."""
    ok = isinstance(name, str) and 0 < len(name) <= 64 and name[0] not in ".-" and all(
        c.isalnum() or c in "_-." for c in name)
    if not ok:
        raise PathRefused(f"{what} {name!r}: use letters, digits, '_', '-' and '.' (not first), at most 64")
    return name
