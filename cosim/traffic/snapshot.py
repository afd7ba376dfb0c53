"""What SUMO shows each tick, as a :class:`~cosim.world.state.TrafficSnapshot`.

:class:`TrafficWatch` keeps the set of other vehicles and persons from SUMO's departed/arrived lists
and reads their position, angle and speed from subscriptions (no per-call getters on the hot path;
``use_subscriptions=False`` reads the same with getters, for the benchmark). :func:`build_snapshot`
turns those raw SUMO values into the snapshot (pure).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cosim.traffic.sumo_frames import INVALID_SUMO_VALUE, footprints_from_front, sumo_angle_to_heading
from cosim.traffic.sumo_types import EGO_ID, SCRIPTED_PREFIX
from cosim.world.state import TrafficSnapshot

#: SUMO link state letter -> our light colour ('g' go, 'y' amber, 'r' stop)
LIGHT_COLOUR = {"G": "g", "g": "g", "y": "y", "Y": "y", "u": "r", "r": "r", "R": "r", "s": "r",
                "o": "y", "O": "g"}


def light_colours(light_links: dict[int, tuple[str, int]], tls_state: dict[str, str]) -> dict[int, str]:
    """Colour of each grid light zone from the state strings of SUMO's lights (a missing link is red)."""
    out = {}
    for zi, (tls, li) in light_links.items():
        state = tls_state.get(tls, "")
        out[zi] = LIGHT_COLOUR.get(state[li], "r") if li < len(state) else "r"
    return out


def build_snapshot(t_run_s: float, light_states: dict[int, str], vids, pos, ang, spd, dims, pids, ppos, pang, pspd,
                   scripted) -> TrafficSnapshot:
    """The snapshot from SUMO's raw values (front-bumper positions, SUMO angles); teleporting ones left out.

    ``scripted`` is (ids, xy, heading, speed) of the scripted walkers, appended to SUMO's persons.
    """
    s_ids, s_xy, s_hd, s_sp = scripted
    if vids:
        pos = np.asarray(pos, float)
        ok = pos[:, 0] > INVALID_SUMO_VALUE / 2
        heading = sumo_angle_to_heading(np.asarray(ang, float))
        dims = np.asarray(dims, float)
        fps = footprints_from_front(pos, np.atleast_1d(heading), dims[:, 0], dims[:, 1])[ok]
        vids = tuple(v for v, k in zip(vids, ok) if k)
        vspeed = np.asarray(spd, float)[ok]
    else:
        fps, vids, vspeed = np.zeros((0, 4, 2)), (), np.zeros(0)
    if pids:
        ppos_a = np.asarray(ppos, float)
        ok = ppos_a[:, 0] > INVALID_SUMO_VALUE / 2
        person_ids = tuple(p for p, k in zip(pids, ok) if k) + tuple(s_ids)
        pxy = np.concatenate([ppos_a[ok], np.asarray(s_xy, float).reshape(-1, 2)])
        phd = np.concatenate([np.atleast_1d(sumo_angle_to_heading(np.asarray(pang, float)))[ok], s_hd])
        psp = np.concatenate([np.asarray(pspd, float)[ok], s_sp])
    else:
        person_ids = tuple(s_ids)
        pxy = np.asarray(s_xy, float).reshape(-1, 2)
        phd, psp = np.asarray(s_hd, float), np.asarray(s_sp, float)
    return TrafficSnapshot(time_s=t_run_s, light_states=light_states,
                           person_ids=person_ids, persons_xy=pxy, persons_heading=phd, persons_speed=psp,
                           vehicle_ids=vids, vehicle_footprints=fps, vehicle_speed=vspeed)


class TrafficWatch:
    """The other vehicles and persons of a running SUMO, and the light states, read each tick."""

    def __init__(self, api: Any, light_links: dict[int, tuple[str, int]], use_subscriptions: bool):
        self.api = api
        self.light_links = light_links
        self.use_subscriptions = use_subscriptions
        self.vehicles: dict[str, tuple[float, float]] = {}   # id -> (length, width), in depart order
        self.persons: dict[str, None] = {}
        #: this step's state string of each light of the grid's light zones (light id -> SUMO's state)
        self.light_states: dict[str, str] = {}

    def subscribe(self) -> None:
        """Subscribe to departures/arrivals and to the grid's lights (nothing without subscriptions)."""
        if not self.use_subscriptions:
            return
        api, tc = self.api, self.api.constants
        api.simulation.subscribe([tc.VAR_DEPARTED_VEHICLES_IDS, tc.VAR_ARRIVED_VEHICLES_IDS,
                                  tc.VAR_DEPARTED_PERSONS_IDS, tc.VAR_ARRIVED_PERSONS_IDS])
        for tls in sorted({t for t, _ in self.light_links.values()}):
            api.trafficlight.subscribe(tls, [tc.TL_RED_YELLOW_GREEN_STATE])

    def track_departures(self) -> bool:
        """Follow this step's departures and arrivals; True when the ego arrived (SUMO dropped it)."""
        if not self.use_subscriptions:
            return False
        api, tc = self.api, self.api.constants
        ego_arrived = False
        res = api.simulation.getSubscriptionResults()
        for vid in res.get(tc.VAR_ARRIVED_VEHICLES_IDS, ()):
            if vid == EGO_ID:
                ego_arrived = True
            self.vehicles.pop(vid, None)
        for vid in res.get(tc.VAR_DEPARTED_VEHICLES_IDS, ()):
            if vid == EGO_ID or vid.startswith(SCRIPTED_PREFIX):
                continue
            api.vehicle.subscribe(vid, [tc.VAR_POSITION, tc.VAR_ANGLE, tc.VAR_SPEED])
            self.vehicles[vid] = (api.vehicle.getLength(vid), api.vehicle.getWidth(vid))
        for pid in res.get(tc.VAR_ARRIVED_PERSONS_IDS, ()):
            self.persons.pop(pid, None)
        for pid in res.get(tc.VAR_DEPARTED_PERSONS_IDS, ()):
            if pid.startswith(SCRIPTED_PREFIX):
                continue
            api.person.subscribe(pid, [tc.VAR_POSITION, tc.VAR_ANGLE, tc.VAR_SPEED])
            self.persons[pid] = None
        return ego_arrived

    def _tls_states(self) -> dict[str, str]:
        tc = self.api.constants
        if self.use_subscriptions:
            return {tls: r[tc.TL_RED_YELLOW_GREEN_STATE]
                    for tls, r in self.api.trafficlight.getAllSubscriptionResults().items()}
        return {tls: self.api.trafficlight.getRedYellowGreenState(tls)
                for tls in sorted({t for t, _ in self.light_links.values()})}

    def snapshot(self, t_run_s: float, scripted) -> TrafficSnapshot:
        self.light_states = self._tls_states()
        lights = light_colours(self.light_links, self.light_states)
        raw = self._raw_subscribed() if self.use_subscriptions else self._raw_getters()
        return build_snapshot(t_run_s, lights, *raw, scripted)

    def _raw_subscribed(self):
        """This step's subscription results (ids in SUMO's order)."""
        api, tc = self.api, self.api.constants
        P, A, S = tc.VAR_POSITION, tc.VAR_ANGLE, tc.VAR_SPEED
        vres = api.vehicle.getAllSubscriptionResults()
        vids = [v for v in vres if v in self.vehicles]
        rs = [vres[v] for v in vids]
        pres = api.person.getAllSubscriptionResults()
        pids = [p for p in pres if p in self.persons]
        ps = [pres[p] for p in pids]
        return (vids, [r[P] for r in rs], [r[A] for r in rs], [r[S] for r in rs], [self.vehicles[v] for v in vids],
                pids, [r[P] for r in ps], [r[A] for r in ps], [r[S] for r in ps])

    def _raw_getters(self):
        """The same values with per-call getters (the slow way; kept for the benchmark)."""
        v = self.api.vehicle
        vids = [x for x in v.getIDList() if x != EGO_ID and not x.startswith(SCRIPTED_PREFIX)]
        pos = [v.getPosition(x) for x in vids]
        ang = [v.getAngle(x) for x in vids]
        spd = [v.getSpeed(x) for x in vids]
        dims = [(v.getLength(x), v.getWidth(x)) for x in vids]
        p = self.api.person
        pids = [x for x in p.getIDList() if not x.startswith(SCRIPTED_PREFIX)]
        return (vids, pos, ang, spd, dims, pids, [p.getPosition(x) for x in pids],
                [p.getAngle(x) for x in pids], [p.getSpeed(x) for x in pids])
