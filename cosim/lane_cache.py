"""The car lanes of a SUMO net, read once and cached on disk: a run, `cosim show` and `cosim scenario new`
on a big net need not parse its XML (the street names are in the arrays too).

Reading a net with sumolib costs seconds and a few hundred MB on a large map (5 km x 5 km: 5.5 s,
180 MB); the :class:`~cosim.world.lane_network.LaneNetwork` made from it is a few MB of arrays. This
adapter keeps those arrays under runs/.cache/lanes/, keyed by the net file (path, size, modification
time) and the LaneNetwork schema, as a plain ``.npz`` (no pickles), written whole then renamed.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import tempfile
from pathlib import Path

import numpy as np

from cosim import paths
from cosim.world.lane_network import LaneNetwork, load_lane_network

#: fields held as lists of strings (the rest are numpy arrays, and ``name``)
_STRING_LISTS = ("lane_ids", "edge_ids", "edge_names", "conn_dir")


def lane_cache_file(net_file: str | Path) -> Path:
    p = Path(net_file).resolve()
    st = p.stat()
    key = hashlib.sha256(f"{p}|{st.st_size}|{st.st_mtime_ns}|{LaneNetwork.SCHEMA_VERSION}".encode()).hexdigest()[:24]
    return paths.RUNS_DIR / ".cache" / "lanes" / f"{key}.npz"


def lane_cache_holds(net_file: str | Path) -> bool:
    """Whether the cache holds this net's lanes (then reading them costs no parse of the net)."""
    try:
        return lane_cache_file(net_file).is_file()
    except OSError:
        return False


def cached_lane_network(net_file: str | Path, cache: bool = True) -> LaneNetwork:
    """``load_lane_network(net_file)``, from the cache when the net file is the one cached."""
    if not cache:
        return load_lane_network(net_file)
    try:
        cache_file = lane_cache_file(net_file)
    except OSError:
        return load_lane_network(net_file)  # its error names the missing net
    if cache_file.is_file():
        try:
            return _read(cache_file)
        except (OSError, ValueError, KeyError):
            pass  # a broken cache file is made again
    lanes = load_lane_network(net_file)
    try:
        cache_file.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=cache_file.parent, suffix=".npz")
        with os.fdopen(fd, "wb") as f:
            _write(lanes, f)
        os.replace(tmp, cache_file)
    except OSError:
        pass  # a read-only project: no cache, the lanes are still right
    return lanes


def _write(lanes: LaneNetwork, f) -> None:
    arrays = {}
    for fld in dataclasses.fields(LaneNetwork):
        v = getattr(lanes, fld.name)
        arrays[fld.name] = np.asarray(v, dtype=str) if fld.name in _STRING_LISTS or fld.name == "name" else v
    np.savez(f, **arrays)


def _read(cache_file: Path) -> LaneNetwork:
    with np.load(cache_file, allow_pickle=False) as d:
        kw = {}
        for fld in dataclasses.fields(LaneNetwork):
            v = d[fld.name]
            if fld.name in _STRING_LISTS:
                kw[fld.name] = [str(s) for s in v]
            elif fld.name == "name":
                kw[fld.name] = str(v)
            else:
                kw[fld.name] = np.array(v)
        return LaneNetwork(**kw)
