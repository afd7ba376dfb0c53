"""A scenario's route as the planner takes it: every checkpoint in world metres, both headings known.

Checkpoints may be written in world metres, lat/lon or as a SUMO edge/lane position
(cosim.scenario.Checkpoint); :mod:`cosim.world.checkpoint_formats` places each in world metres. A start
or end heading left out is the direction of the lane there: the lane itself for an edge/lane position,
else the car lane the lanes planner snaps the point to (:meth:`LaneGraph.snap`, no heading given). A
heading that is given, 0 included, is kept. A route already in world metres with both headings comes
back as it is (the same run id, the same log).
"""

from __future__ import annotations

import math

import numpy as np

from cosim.guidance.lane_route import LaneRouteError
from cosim.guidance.lanes_mode import lane_graph, min_turn_radius_m
from cosim.scenario import LaneCheckpoint, LatLonCheckpoint, RouteConfig, VehicleConfig, XYCheckpoint
from cosim.world.checkpoint_formats import CheckpointFormatError, lane_point, latlon_point
from cosim.world.lane_network import LaneNetwork


def route_needs_lanes(route: RouteConfig) -> bool:
    """Does resolving this route need the map's lanes (a lane position, or a heading to take from a lane)?"""
    return (route.start_heading_deg is None and _own_heading(route, 0) is None
            or route.end_heading_deg is None and _own_heading(route, -1) is None
            or any(isinstance(cp, LaneCheckpoint) for cp in route.checkpoints))


def _own_heading(route: RouteConfig, i: int) -> float | None:
    return getattr(route.checkpoints[i], "heading_deg", None) if route.checkpoints else None


def checkpoint_xy(cp, i: int, georeference: dict | None, lanes: LaneNetwork | None,
                  map_name: str = "") -> tuple[np.ndarray, float | None]:
    """World metres of checkpoint ``i`` and its lane's heading (rad) when it was given on a lane."""
    field = f"route.checkpoints[{i}]"
    if isinstance(cp, tuple):
        return np.asarray(cp, float), None
    if isinstance(cp, XYCheckpoint):
        return np.array([cp.x, cp.y], float), None
    if isinstance(cp, LatLonCheckpoint):
        return latlon_point(georeference, cp.lat, cp.lon, field, map_name), None
    if isinstance(cp, LaneCheckpoint):
        xy, heading, _ = lane_point(lanes, cp.pos_m, field, edge=cp.edge, lane=cp.lane)
        return xy, heading
    raise TypeError(f"{field}: unknown checkpoint {cp!r}")


def snapped_lane_heading_rad(lanes: LaneNetwork, vehicle: VehicleConfig, index: int, xy: np.ndarray) -> float:
    """The direction of the car lane the lanes planner snaps checkpoint ``index`` to (no heading given)."""
    return lane_graph(lanes, min_turn_radius_m(vehicle)).snap(index, np.asarray(xy, float), None).heading_rad


def resolve_route(route: RouteConfig, georeference: dict | None, lanes: LaneNetwork | None,
                  vehicle: VehicleConfig, map_name: str = "") -> RouteConfig:
    """The route in world metres with both headings (see the module); a CheckpointFormatError names the field."""
    if route.resolved:
        return route
    K = len(route.checkpoints)
    placed = [checkpoint_xy(cp, i, georeference, lanes, map_name) for i, cp in enumerate(route.checkpoints)]
    headings = []
    for name, i in (("start_heading_deg", 0), ("end_heading_deg", K - 1)):
        given = getattr(route, name)
        if given is None and K:
            given = _own_heading(route, i)
        if given is None and K:
            given = _heading_from_lane(name, i, placed[i], lanes, vehicle, map_name)
        headings.append(given)
    return RouteConfig(checkpoints=[(float(xy[0]), float(xy[1])) for xy, _ in placed],
                       start_heading_deg=headings[0], end_heading_deg=headings[1])


def _heading_from_lane(name: str, i: int, placed: tuple[np.ndarray, float | None], lanes: LaneNetwork | None,
                       vehicle: VehicleConfig, map_name: str) -> float:
    xy, lane_heading = placed
    if lane_heading is not None:
        return math.degrees(lane_heading)
    if lanes is None:
        raise CheckpointFormatError(
            f"route.{name}: left out, so it would be the direction of the lane at checkpoint {i}, but map "
            f"{map_name!r} has no SUMO net; give it (degrees counter-clockwise from east)")
    try:
        return math.degrees(snapped_lane_heading_rad(lanes, vehicle, i, xy))
    except LaneRouteError as e:
        raise CheckpointFormatError(f"route.{name}: left out, so it is the direction of the lane at checkpoint "
                                    f"{i}, but {e}") from None
