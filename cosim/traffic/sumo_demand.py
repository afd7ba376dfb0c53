"""Other traffic put into a running SUMO: seeded random trips and crossing persons, and single vehicles.

The trips are named ``veh0, veh1, ...`` and the persons ``ped0, ped1, ...``, unless a file SUMO
loaded (a map's route files from `cosim import sumocfg`, the scenario's ``traffic.route_file``)
names one of its own objects that way: then the prefix is another that none of them uses.
"""

from __future__ import annotations

import re
from typing import Any, Iterable

import numpy as np

from cosim.scenario import TrafficConfig
from cosim.traffic.demand import CrossingWalk, PoissonArrivals
from cosim.traffic.sumo_types import TRAFFIC_TYPE, traci_exception
from cosim.world.sumo_material import sumo_object_ids

#: SUMO's options naming the files whose objects the generated ids must not meet
LOADED_FILE_OPTIONS = ("additional-files", "route-files")


def loaded_object_ids(api: Any) -> frozenset[str]:
    """The ids of the vehicles, persons and routes in the files the running SUMO was started with."""
    files: list[str] = []
    for option in LOADED_FILE_OPTIONS:
        try:
            value = api.simulation.getOption(option)
        except traci_exception(api):
            value = ""
        files += [f.strip() for f in str(value).split(",") if f.strip()]
    return sumo_object_ids(files, "a file SUMO loaded")


def free_id_prefix(base: str, taken_ids: Iterable[str]) -> str:
    """``base``, or the first of ``cosim_base``, ``cosim2_base``, ... such that no id of ``taken_ids`` is the
    prefix followed by digits, nor its route ``r_`` + that (the ids and route ids this module makes)."""
    taken = frozenset(taken_ids)
    k = 1
    prefix = base
    while True:
        pattern = re.compile(rf"(r_)?{re.escape(prefix)}\d+")
        if not any(pattern.fullmatch(i) for i in taken):
            return prefix
        k += 1
        prefix = f"cosim_{base}" if k == 2 else f"cosim{k - 1}_{base}"


class SumoDemand:
    """Adds the scenario's demand to SUMO: Poisson trips on ``trip_edges`` (by length) and walks over crossings."""

    def __init__(self, api: Any, rng: np.random.Generator, trip_edges: list[str], trip_lengths_m: np.ndarray,
                 walks: list[CrossingWalk], traffic: TrafficConfig):
        self.api = api
        taken = loaded_object_ids(api)
        #: the prefixes of the trips' and persons' ids: clear of every id in the files SUMO loaded
        self.vehicle_prefix = free_id_prefix("veh", taken)
        self.person_prefix = free_id_prefix("ped", taken)
        self.rng = rng
        self.trip_edges = trip_edges
        lengths = np.asarray(trip_lengths_m, float)
        self.trip_weights = lengths / lengths.sum() if len(lengths) else lengths
        self.walks = walks
        self.vehicle_arrivals = PoissonArrivals(traffic.vehicles_per_hour, rng) if trip_edges else None
        self.person_arrivals = PoissonArrivals(traffic.persons_per_hour, rng) if walks else None
        self.n_vehicles_added = 0
        self.n_persons_added = 0

    def add_vehicle(self, vehicle_id: str, edges: list[str], *, depart_pos_m: float | str = "base",
                    depart_speed: float | str = "0", depart_lane: str = "best") -> None:
        """Insert one other vehicle now on ``edges``."""
        rid = f"r_{vehicle_id}"
        self.api.route.add(rid, list(edges))
        self.api.vehicle.add(vehicle_id, rid, typeID=TRAFFIC_TYPE, depart="now", departLane=depart_lane,
                             departPos=str(depart_pos_m), departSpeed=str(depart_speed))

    def add_random_trip(self, depart_pos: str = "base") -> bool:
        if not self.trip_edges:
            return False
        api, rng = self.api, self.rng
        for _ in range(8):
            i, j = rng.choice(len(self.trip_edges), size=2, replace=True, p=self.trip_weights)
            if i == j:
                continue
            try:
                edges = list(api.simulation.findRoute(self.trip_edges[i], self.trip_edges[j], vType=TRAFFIC_TYPE).edges)
            except traci_exception(api):
                edges = []
            if len(edges) >= 2:
                vid = f"{self.vehicle_prefix}{self.n_vehicles_added}"
                self.n_vehicles_added += 1
                self.add_vehicle(vid, edges, depart_pos_m=depart_pos, depart_speed="0")
                return True
        return False

    def add_crossing_person(self, depart_s: float) -> bool:
        if not self.walks:
            return False
        api, rng = self.api, self.rng
        w = self.walks[int(rng.integers(len(self.walks)))]
        pid = f"{self.person_prefix}{self.n_persons_added}"
        self.n_persons_added += 1
        pos = max(0.0, w.from_length_m - float(rng.uniform(2.0, 15.0)))
        arrive = min(w.to_length_m, float(rng.uniform(2.0, 15.0)))
        try:
            api.person.add(pid, w.from_edge, pos, depart=depart_s)
            api.person.appendWalkingStage(pid, [w.from_edge, w.to_edge], arrive)
        except traci_exception(api):
            return False
        return True

    def add_due(self, t_next_s: float) -> None:
        """Add the trips and persons whose Poisson departure falls at or before ``t_next_s``."""
        if self.vehicle_arrivals is not None:
            for _ in range(self.vehicle_arrivals.due(t_next_s)):
                self.add_random_trip()
        if self.person_arrivals is not None:
            for _ in range(self.person_arrivals.due(t_next_s)):
                self.add_crossing_person(self.api.simulation.getTime())
