"""SUMO's link logic for the ego's next link, gathered each tick into :class:`~cosim.world.state.LinkFacts`.

SUMO knows the ego's approach because its route is the planned lane route (``ego_in_sumo.py``), so
``vehicle.getNextLinks`` names the link it is about to use (state letter, distance, internal lane) and
``vehicle.getJunctionFoes`` the vehicles whose way crosses it there, with SUMO's verdict of who
responds to whom. Persons are gathered from the crossings the link's internal lane passes over
(found once per internal lane from the net's shapes): on the crossing, or walking on a walking area
beside it with the crossing as their next edge. No rule is applied here: control judges the facts.

Cost per tick (the facts are gathered every tick): the ego's lane and its position on it (two cheap
getters); the link list only once per stay on a lane, as SUMO's first link from a lane follows from the
lane and the route alone (its best lanes), except the state letter, which for a signalised link is the
light's state at the link's index (the snapshot's state strings) and fixed for every other link.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cosim.traffic.sumo_types import EGO_ID, traci_exception
from cosim.world.state import JunctionFoe, LinkFacts

#: links and foes are gathered this far ahead of the ego's front (m)
LINK_LOOKAHEAD_M = 60.0
#: the ego's leader is looked for this far ahead (m)
LEADER_LOOKAHEAD_M = 50.0
#: a person beside a crossing counts as stepping onto it only when walking faster than this (m/s)
PERSON_WALKING_MPS = 0.2


def _segments_cross(a: np.ndarray, b: np.ndarray) -> bool:
    """Do two polylines ((N, 2), (M, 2)) cross or touch (proper segment intersection test)?"""
    p, r = a[:-1], a[1:] - a[:-1]
    q, s = b[:-1], b[1:] - b[:-1]
    if not len(p) or not len(q):
        return False
    d = q[None, :, :] - p[:, None, :]
    den = r[:, None, 0] * s[None, :, 1] - r[:, None, 1] * s[None, :, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (d[..., 0] * s[None, :, 1] - d[..., 1] * s[None, :, 0]) / den
        u = (d[..., 0] * r[:, None, 1] - d[..., 1] * r[:, None, 0]) / den
    return bool(np.any((den != 0) & (t >= 0) & (t <= 1) & (u >= 0) & (u <= 1)))


class LinkWatch:
    """Gathers the ego's next-link facts from a running SUMO and its sumolib net."""

    def __init__(self, api: Any, net):
        self.api = api
        self.net = net
        self._crossings_of_via: dict[str, tuple[tuple[str, tuple[str, ...]], ...]] = {}
        self._lane_length_m: dict[str, float] = {}
        self._junction_of_via: dict[str, str] = {}
        #: the ego's first link from the lane it stays on (``_link_lane``, None: none known) with its route
        #: (``_link_route``: the count of routes given): (internal lane, state letter, (light, link index) when
        #: a light sets the letter), or None when the lane has no link; forgotten when the ego leaves the lane
        #: (another lane, a junction, off the net) or gets another route
        self._link_lane: str | None = None
        self._link_route = -1
        self._link_entry: tuple[str, str, tuple[str, int] | None] | None = None
        #: internal lane -> (light, link index) of every signalised link (None: not gathered yet)
        self._light_of_via: dict[str, tuple[str, int]] | None = None
        #: this step: SUMO runs a vehicle besides the ego / has any person (no: no leader, foe or walker to ask
        #: for); the persons are counted when first asked (None: not yet this step)
        self._others_driving = True
        self._persons_walking: bool | None = None

    def count_road_users(self, others: int | None = None, persons: int | None = None) -> None:
        """Count this step's road users, after each step and before the facts.

        ``others`` / ``persons``: at least as many vehicles besides the ego / persons as SUMO runs, when the
        caller follows its departures and arrivals (the bridge's subscriptions), so SUMO is not asked; None:
        SUMO is asked (the vehicles now, the persons only when a link in reach asks for its crossings).
        A leader or junction foe is a running vehicle and a person on a crossing a running person, so when
        the ego drives alone (or no one walks) those queries are skipped: their answer is known to be empty.
        """
        self._others_driving = (others > 0) if others is not None else self.api.vehicle.getIDCount() > 1
        self._persons_walking = (persons > 0) if persons is not None else None

    def _anyone_walking(self) -> bool:
        if self._persons_walking is None:
            self._persons_walking = self.api.person.getIDCount() > 0
        return self._persons_walking

    def _lane_length(self, lane: str) -> float:
        """SUMO's length of a lane (cached: lane lengths do not change during a run)."""
        length = self._lane_length_m.get(lane)
        if length is None:
            length = self._lane_length_m[lane] = self.api.lane.getLength(lane)
        return length

    def _junction(self, via_lane: str) -> str:
        """The junction an internal lane belongs to (cached)."""
        junction = self._junction_of_via.get(via_lane)
        if junction is None:
            junction = self._junction_of_via[via_lane] = self.api.lane.getEdgeID(via_lane)[1:].rsplit("_", 1)[0]
        return junction

    def _crossings(self, via_lane: str) -> tuple[tuple[str, tuple[str, ...]], ...]:
        """(crossing edge, walking areas beside it) for every crossing the internal lane passes over (cached)."""
        if via_lane in self._crossings_of_via:
            return self._crossings_of_via[via_lane]
        out = []
        try:
            lane = self.net.getLane(via_lane)
            junction = lane.getEdge().getFromNode()
            shape = np.asarray(lane.getShape(), float)
            for e in sorted(self.net.getEdges(withInternal=True), key=lambda e: e.getID()):
                if e.getFunction() != "crossing" or e.getFromNode() is not junction:
                    continue
                if _segments_cross(shape, np.asarray(e.getLanes()[0].getShape(), float)):
                    beside = tuple(sorted({w.getID() for w in list(e.getIncoming()) + list(e.getOutgoing())
                                           if w.getFunction() == "walkingarea"}))
                    out.append((e.getID(), beside))
        except (KeyError, AttributeError, IndexError):
            out = []
        self._crossings_of_via[via_lane] = tuple(out)
        return self._crossings_of_via[via_lane]

    def _crossing_persons(self, via_lane: str) -> tuple[str, ...]:
        if not self._crossings(via_lane) or not self._anyone_walking():
            return ()
        api, ids = self.api, []
        for crossing, beside in self._crossings(via_lane):
            ids += list(api.edge.getLastStepPersonIDs(crossing))
            for w in beside:
                for pid in api.edge.getLastStepPersonIDs(w):
                    try:
                        # walking up to it; one standing at the kerb waits for the cars (SUMO's crossing
                        # without priority) and is passed, else the two would wait for each other
                        if api.person.getNextEdge(pid) == crossing and api.person.getSpeed(pid) > PERSON_WALKING_MPS:
                            ids.append(pid)
                    except traci_exception(api):
                        continue
        return tuple(sorted(set(ids)))

    def leader_id(self) -> str:
        """SUMO's leader of the ego on its route within :data:`LEADER_LOOKAHEAD_M` ('' when none)."""
        if not self._others_driving:
            return ""
        try:
            found = self.api.vehicle.getLeader(EGO_ID, LEADER_LOOKAHEAD_M)
        except traci_exception(self.api):
            return ""
        return str(found[0]) if found and found[0] else ""

    def _light_links(self) -> dict[str, tuple[str, int]]:
        """Internal lane -> (light, link index) of every link a traffic light controls (gathered once)."""
        if self._light_of_via is None:
            api, found = self.api, {}
            for tls in api.trafficlight.getIDList():
                for index, links in enumerate(api.trafficlight.getControlledLinks(tls)):
                    for _from_lane, _to_lane, via in links:
                        if via:
                            found[via] = (tls, index)
            self._light_of_via = found
        return self._light_of_via

    def _asked_first_link(self) -> tuple[str, str] | None:
        """(internal lane, state letter) of the ego's first link, asked of SUMO (None: no link)."""
        links = self.api.vehicle.getNextLinks(EGO_ID)
        if not links:
            return None
        # (lane, priority, open, foe, internal lane, state, direction, length)
        return (links[0][4], links[0][5]) if links[0][4] else None

    def _learn_first_link(self, lane: str, route_given: int) -> tuple[str, str] | None:
        """Ask SUMO for the ego's first link from ``lane``, and keep it while the ego stays there on this route.

        While the ego stays on a lane with one route the link is the same: SUMO's best lanes change only with
        the lane's edge or the route (a route SUMO gives the ego itself, by moveToXY off its route, starts on
        another lane). Only the letter of a signalised link changes (:meth:`_known_first_link`).
        """
        link = self._asked_first_link()
        self._link_lane, self._link_route = lane, route_given
        self._link_entry = None if link is None else (*link, self._light_links().get(link[0]))
        return link

    def _known_first_link(self, light_states: dict[str, str]) -> tuple[str, str] | None:
        """The kept first link, its letter now: a light's state at the link's index (``light_states``, else
        asked), fixed for every other link."""
        entry = self._link_entry
        if entry is None:
            return None
        via, state, light = entry
        if light is not None:
            tls, index = light
            tls_state = light_states.get(tls)
            if tls_state is None:
                tls_state = self.api.trafficlight.getRedYellowGreenState(tls)
            state = tls_state[index]
        return via, state

    def facts(self, route_given: int | None = None, light_states: dict[str, str] | None = None) -> LinkFacts | None:
        """The ego's next link within :data:`LINK_LOOKAHEAD_M` (None: none, or the ego is on a junction).

        ``route_given``: how many routes SUMO was given for the ego so far (insertions and replacements;
        the first link of a lane is then kept while the ego stays on it); None: the link list is asked every
        tick. ``light_states``: the state strings of the lights the caller has this step (id -> state).
        """
        api = self.api
        try:
            lane = api.vehicle.getLaneID(EGO_ID)
            if lane != self._link_lane:
                self._link_lane = None  # it left the lane: a link known of it may not hold when it is back
            if not lane or lane.startswith(":"):
                return None            # off the net, or on the junction: committed
            # the first link leaves the ego's lane at its end
            length_m = self._lane_length_m.get(lane)
            distance_m = (self._lane_length(lane) if length_m is None else length_m) - \
                api.vehicle.getLanePosition(EGO_ID)
            if distance_m > LINK_LOOKAHEAD_M:
                return None            # too far for any link to matter: its list is not asked for
            if route_given is None:
                link = self._asked_first_link()
            elif lane == self._link_lane and route_given == self._link_route:
                link = self._known_first_link(light_states or {})
            else:
                link = self._learn_first_link(lane, route_given)
        except traci_exception(api):
            self._link_lane = None
            return None
        if link is None:
            return None
        via, state = link
        junction = self._junction(via)
        prefix = f":{junction}_"
        foes = []
        for (foe_id, ego_d, foe_d, ego_exit, foe_exit, ego_lane, _foe_lane, ego_resp, _foe_resp) in \
                (api.vehicle.getJunctionFoes(EGO_ID, distance_m + 30.0) if self._others_driving else ()):
            if not ego_lane.startswith(prefix) or foe_exit <= 0.0:
                continue
            foes.append(JunctionFoe(str(foe_id), float(ego_d), float(foe_d), float(ego_exit), float(foe_exit),
                                    float(api.vehicle.getSpeed(foe_id)), bool(ego_resp)))
        persons = () if self._persons_walking is False else self._crossing_persons(via)  # False: no one walks
        return LinkFacts(state=str(state), distance_m=float(distance_m), junction_id=junction, via_lane=str(via),
                         foes=tuple(foes), crossing_person_ids=persons)
