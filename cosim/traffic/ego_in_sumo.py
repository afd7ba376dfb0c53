"""The ego car as a SUMO vehicle: its route, its insertion, and its pose put there each tick.

It rides the planned lane route (the plan's edges; grid plans: a route matched along the path) and is moved to the FMU pose each tick (``moveToXY``
keepRoute=2 with its real speed), so SUMO traffic follows it, yields to it at junctions and sees it
at lights; off the network it stays in SUMO (remote-controlled, off-road).
"""

from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np

from cosim.traffic.sumo_command import SumoError
from cosim.traffic.sumo_frames import heading_to_sumo_angle, sumo_angle_to_heading
from cosim.traffic.sumo_types import EGO_ID, EGO_TYPE, traci_exception
from cosim.world.net_lanes import LaneMatcher
from cosim.world.state import VehicleState

#: the ego is mapped onto a lane only this close to it; farther it is off-road (no phantom on a far lane)
EGO_MATCH_M = 4.0


class EgoInSumo:
    """The ego's SUMO vehicle in one running SUMO."""

    def __init__(self, api: Any, make_matcher: Callable[[], LaneMatcher], *, front_offset_m: float,
                 fallback_edges: list[str], net_name: str):
        self.api = api
        self._make_matcher = make_matcher  # built on first use: a lanes-mode plan gives the route itself
        self._matcher: LaneMatcher | None = None
        self.front_offset_m = front_offset_m
        self.fallback_edges = fallback_edges
        self.net_name = net_name
        self.in_sumo = False
        self.route_n = 0
        #: counts every route SUMO was given for the ego (insertions and replacements)
        self.routes_given = 0
        self.edges: list[str] = []

    @property
    def matcher(self) -> LaneMatcher:
        """The matcher of points onto the car lanes (a grid plan's route, a pose's lane)."""
        if self._matcher is None:
            self._matcher = self._make_matcher()
        return self._matcher

    def route_along(self, path_xy: np.ndarray, state: VehicleState) -> list[str]:
        """A connected SUMO route following the planned path (gaps filled by SUMO's router)."""
        api = self.api
        seq = self.matcher.edge_sequence(path_xy) if len(path_xy) else []
        if not seq:
            seq = [e for e in self.matcher.match(np.array([[state.x, state.y]]), np.array([state.theta])) if e]
        if not seq:  # nowhere near a lane in the right direction: take the nearest car edge of any direction
            try:
                edge, _, _ = api.simulation.convertRoad(state.x, state.y, False, "passenger")
                seq = [edge] if edge and not edge.startswith(":") else []
            except Exception:  # noqa: BLE001
                seq = []
        if not seq:
            seq = self.fallback_edges[:1]
        if not seq:
            raise SumoError(f"{self.net_name} has no edge a car may use: cannot place the ego")
        route = [seq[0]]
        for e in seq[1:]:
            if e == route[-1]:
                continue
            try:
                r = api.simulation.findRoute(route[-1], e, vType=EGO_TYPE)
                edges = list(r.edges)
            except Exception:  # noqa: BLE001 - no route: keep the edges we have
                edges = []
            if len(edges) >= 2 and edges[0] == route[-1] and edges[-1] == e:
                route.extend(edges[1:])
            # an unreachable edge (e.g. a path shortcut off the net) is skipped; moveToXY still follows the car
        return route

    def route_of_plan(self, edges: list[str]) -> list[str]:
        """The planned lane route's edges as a SUMO route: repeats dropped, any gap filled by SUMO's router.

        This is the route the ego drives, so SUMO knows its approach to every junction on it and its traffic
        yields at the ego's priority links ([] when ``edges`` is empty).
        """
        route: list[str] = []
        for e in edges:
            if e.startswith(":") or (route and e == route[-1]):
                continue
            if route:
                try:
                    fill = list(self.api.simulation.findRoute(route[-1], e, vType=EGO_TYPE).edges)
                except traci_exception(self.api):
                    fill = []
                if len(fill) >= 2 and fill[0] == route[-1] and fill[-1] == e:
                    route.extend(fill[1:])
                    continue
            route.append(e)
        return route

    def replace_route(self, edges: list[str]) -> bool:
        """After a replan: drive the new plan's edges from here (False when SUMO refuses them; the old stays)."""
        route = self.route_of_plan(edges)
        if not route or not self.in_sumo:
            return False
        try:
            self.api.vehicle.setRoute(EGO_ID, route)
        except traci_exception(self.api):
            return False
        self.edges = route
        self.routes_given += 1
        return True

    def front_xy(self, state: VehicleState) -> tuple[float, float]:
        return (state.x + self.front_offset_m * math.cos(state.theta),
                state.y + self.front_offset_m * math.sin(state.theta))

    def insert(self, state: VehicleState) -> None:
        api = self.api
        self.route_n += 1
        rid = f"ego_route_{self.route_n}"
        api.route.add(rid, self.edges)
        api.vehicle.add(EGO_ID, rid, typeID=EGO_TYPE, depart="now", departSpeed="0")
        api.vehicle.setSpeedMode(EGO_ID, 0)
        api.vehicle.setLaneChangeMode(EGO_ID, 0)
        self.routes_given += 1
        self.in_sumo = True
        self._move_raw(state)

    def _move_raw(self, state: VehicleState) -> None:
        x, y = self.front_xy(state)
        self.api.vehicle.moveToXY(EGO_ID, "", -1, x, y, heading_to_sumo_angle(state.theta), keepRoute=2,
                                  matchThreshold=EGO_MATCH_M)
        self.api.vehicle.setPreviousSpeed(EGO_ID, max(0.0, float(state.v)))

    def move(self, state: VehicleState) -> None:
        """Put the ego at the FMU pose (rear axle) with its real speed; re-inserts it if SUMO dropped it."""
        if not self.in_sumo:
            self.insert(state)
            return
        try:
            self._move_raw(state)
        except traci_exception(self.api):
            self.in_sumo = False
            self.insert(state)

    def pose(self) -> tuple[float, float, float]:
        """SUMO's view of the ego: rear-axle (x, y, heading rad) in our frame (per-call getters; for tests)."""
        fx, fy = self.api.vehicle.getPosition(EGO_ID)
        th = sumo_angle_to_heading(self.api.vehicle.getAngle(EGO_ID))
        return (fx - self.front_offset_m * math.cos(th), fy - self.front_offset_m * math.sin(th), th)
