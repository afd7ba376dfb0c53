"""Checkpoints as people write them, in world metres: lat/lon through the map's georeference, a SUMO
edge or lane position through the net's lanes, and streets by the names the net keeps from OSM.

Plain values in (no scenario types: the world imports none of the other parts), world metres and the
lane's heading out; every error names the field it is about (``field`` is the caller's name for it,
e.g. ``route.checkpoints[0]``) and what would fix it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from cosim.errors import CosimError
from cosim.world.georef import latlon_to_world
from cosim.world.lane_network import LaneNetwork
from cosim.world.polyline import arc_length, point_at_arc_length


class CheckpointFormatError(CosimError):
    """A checkpoint that cannot be placed on the map: the message names the field and the fix."""


def latlon_point(georeference: dict[str, Any] | None, lat_deg: float, lon_deg: float, field: str,
                 map_name: str = "") -> np.ndarray:
    """World metres [x, y] of a latitude/longitude on a georeferenced map."""
    if not georeference:
        raise CheckpointFormatError(
            f"{field}: lat/lon needs a georeferenced map, and map {map_name!r} has none; give the point in world "
            "metres ([x, y]) or on a lane ({edge = .., pos_m = ..}), or import the map from OSM")
    return np.asarray(latlon_to_world(georeference, np.array([lat_deg, lon_deg], float)), float)


def _lane_row(lanes: LaneNetwork, lane_id: str | None, edge_id: str | None, field: str) -> int:
    if lane_id is not None:
        try:
            row = lanes.lane_ids.index(lane_id)
        except ValueError:
            raise CheckpointFormatError(f"{field}.lane: {lane_id!r} is not a car lane of the net {lanes.name!r} "
                                        f"(car lanes are ids like {_examples(lanes)}); `cosim show` draws the "
                                        "streets and their names") from None
        if lanes.lane_internal[row]:
            raise CheckpointFormatError(f"{field}.lane: {lane_id!r} is a junction's internal lane; give a lane "
                                        "of the edge before or after the junction")
        return row
    try:
        edge = lanes.edge_row(edge_id)
    except KeyError:
        raise CheckpointFormatError(f"{field}.edge: {edge_id!r} is not an edge with a car lane in the net "
                                    f"{lanes.name!r} (lanes are named EDGE_INDEX, e.g. {_examples(lanes)}); "
                                    "`cosim show` draws the streets and their names") from None
    if lanes.edge_internal[edge]:
        raise CheckpointFormatError(f"{field}.edge: {edge_id!r} is a junction's internal edge; give the edge "
                                    "before or after the junction")
    return int(lanes.lanes_of_edge(edge)[0])  # the rightmost car lane: where a car drives


def _examples(lanes: LaneNetwork) -> str:
    normal = [lid for lid, internal in zip(lanes.lane_ids, lanes.lane_internal) if not internal][:2]
    return ", ".join(repr(x) for x in normal) or "none"


def lane_point(lanes: LaneNetwork | None, pos_m: float, field: str, edge: str | None = None,
               lane: str | None = None) -> tuple[np.ndarray, float, str]:
    """World metres, heading (rad) and lane id of the point ``pos_m`` along a SUMO lane (or an edge's
    rightmost car lane). ``pos_m`` is SUMO's lane position (its length may differ from the shape's)."""
    if lanes is None:
        raise CheckpointFormatError(f"{field}: an edge or lane position needs the map's SUMO net, and there is "
                                    "none; give the point in world metres ([x, y]) or import the map with a net")
    row = _lane_row(lanes, lane, edge, field)
    shape = lanes.shape(row)
    sumo_len = float(lanes.lane_length_m[row])
    if pos_m > sumo_len + 1e-6:
        raise CheckpointFormatError(f"{field}.pos_m: {pos_m:g} m is beyond the end of lane "
                                    f"{lanes.lane_ids[row]!r}, which is {sumo_len:.2f} m long")
    s = arc_length(shape)
    s_m = pos_m * (s[-1] / sumo_len) if sumo_len > 0 else 0.0
    xy = point_at_arc_length(shape, s_m)
    k = int(np.clip(np.searchsorted(s, s_m, side="right") - 1, 0, len(shape) - 2))
    d = shape[k + 1] - shape[k]
    return xy, math.atan2(float(d[1]), float(d[0])), lanes.lane_ids[row]


@dataclass(frozen=True)
class Street:
    """A named street of the net: the ids of its car edges, in the net's order."""

    name: str
    edges: list[str]


def street_names(lanes: LaneNetwork) -> dict[str, list[str]]:
    """Street name -> the ids of its normal car edges, in the net's order (OSM names are kept by netconvert)."""
    out: dict[str, list[str]] = {}
    for edge_id, internal, name in zip(lanes.edge_ids, lanes.edge_internal, lanes.edge_names):
        name = name.strip()
        if name and not internal:
            out.setdefault(name, []).append(edge_id)
    return out


def find_street(lanes: LaneNetwork, name: str, field: str) -> Street:
    """The net's street called ``name`` (case and spaces ignored; else the one street whose name contains it)."""
    streets = street_names(lanes)
    key = " ".join(name.lower().split())
    exact = [n for n in streets if " ".join(n.lower().split()) == key]
    partial = [n for n in streets if key in n.lower()]
    hits = exact or partial
    if len(hits) == 1:
        return Street(hits[0], streets[hits[0]])
    if not hits:
        known = ", ".join(sorted(streets)[:12]) or "none: the net keeps no street names"
        raise CheckpointFormatError(f"{field}: no street named {name!r} in the net {lanes.name!r} "
                                    f"(its streets: {known}{', ...' if len(streets) > 12 else ''}); give "
                                    "lat,lon or, with --xy, x,y")
    raise CheckpointFormatError(f"{field}: {name!r} matches several streets ({', '.join(sorted(hits))}); "
                                "give the whole name")
