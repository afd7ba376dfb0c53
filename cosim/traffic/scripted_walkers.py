"""Scripted pedestrians in SUMO: each a person moved by ``moveToXY`` plus a 0.5 m shadow vehicle.

The shadow stands on the car lane the walker stands on, so SUMO cars brake for it; in the snapshot
the walkers' positions are the exact scripted ones.
"""

from __future__ import annotations

from typing import Any

from cosim.scenario import PedestrianEvent
from cosim.traffic.demand import ScriptedPedestrian
from cosim.traffic.sumo_frames import heading_to_sumo_angle
from cosim.traffic.sumo_types import SCRIPTED_PREFIX, SHADOW_SUFFIX, SHADOW_TYPE, traci_exception
from cosim.world.state import wrap_angle

SHADOW_MATCH_M = 2.0


class ScriptedWalkers:
    """The scenario's scripted pedestrians, added to SUMO when they start and removed when they end."""

    def __init__(self, events: list[PedestrianEvent]):
        self.walkers: list[ScriptedPedestrian] = [
            ScriptedPedestrian.from_event(f"{SCRIPTED_PREFIX}{i}", ev) for i, ev in enumerate(events)]
        self.in_sumo: set[str] = set()
        self.api: Any = None
        self.fallback_edge = ""

    def attach(self, api: Any, fallback_edge: str) -> None:
        """Use this running SUMO; a walker on no edge is put on ``fallback_edge``."""
        self.api = api
        self.fallback_edge = fallback_edge

    def _edge_at(self, x: float, y: float, first_vclass: str) -> tuple[str, float]:
        for vclass in (first_vclass, "passenger", "pedestrian"):
            try:
                edge, pos, _ = self.api.simulation.convertRoad(x, y, False, vclass)
                if edge and not edge.startswith(":"):
                    return edge, max(0.0, pos)
            except traci_exception(self.api):
                continue
        return self.fallback_edge, 0.0

    def update(self, t_run_s: float) -> None:
        """Move the active walkers (and their shadows) to where they are at ``t_run_s``."""
        api = self.api
        for p in self.walkers:
            live = p.person_id
            if p.active(t_run_s):
                x, y = p.position(t_run_s)
                angle = heading_to_sumo_angle(p.heading_rad)
                shadow = live + SHADOW_SUFFIX
                if live not in self.in_sumo:
                    edge, pos = self._edge_at(x, y, "pedestrian")
                    api.person.add(live, edge, pos, depart=api.simulation.getTime())
                    api.person.appendWaitingStage(live, p.duration_s + 10.0)
                    car_edge, _ = self._edge_at(x, y, "passenger")
                    rid = f"r_{shadow}"
                    api.route.add(rid, [car_edge])
                    api.vehicle.add(shadow, rid, typeID=SHADOW_TYPE, depart="now", departSpeed="0")
                    api.vehicle.setSpeedMode(shadow, 0)
                    self.in_sumo.add(live)
                api.person.moveToXY(live, "", x, y, angle, keepRoute=2)
                # the shadow stands on a car lane only while the walker is on one: SUMO cars brake for it
                api.vehicle.moveToXY(shadow, "", -1, x, y, api.constants.INVALID_DOUBLE_VALUE, keepRoute=2,
                                     matchThreshold=SHADOW_MATCH_M)
                api.vehicle.setPreviousSpeed(shadow, 0.0)
            elif live in self.in_sumo and t_run_s > p.end_time_s:
                for remove, obj_id in ((api.person.remove, live), (api.vehicle.remove, live + SHADOW_SUFFIX)):
                    try:
                        remove(obj_id)
                    except traci_exception(api):
                        pass  # SUMO already removed it
                self.in_sumo.discard(live)

    def arrays(self, t_run_s: float):
        """(ids, xy, heading, speed) of the walkers in SUMO and active at ``t_run_s``."""
        ids, xy, hd, sp = [], [], [], []
        for p in self.walkers:
            if p.person_id in self.in_sumo and p.active(t_run_s):
                ids.append(p.person_id)
                xy.append(p.position(t_run_s))
                hd.append(wrap_angle(p.heading_rad))
                sp.append(p.speed_mps)
        return ids, xy, hd, sp
