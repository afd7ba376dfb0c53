"""Right of way at the next link, from SUMO's link logic (pure: facts in, a decision out).

The traffic layer gathers what SUMO says about the ego's next link (:class:`~cosim.world.state.LinkFacts`:
the link state letter, the distance to its stop line, the foe vehicles with SUMO's verdict of who
responds, the persons on or stepping onto the crossings the ego passes over). This module decides:

- a foe the ego must respond to (SUMO's ``ego_must_yield``) that reaches the conflict area before the
  ego could clear it, plus a gap, or stands in it: stop at the stop line (``yield``);
- a person on or stepping onto a crossing on the ego's way: stop at the stop line (``crossing_person``);
- a stop link ('s') or all-way stop ('w'): a full stop at the stop line first (``stop_link``), then
  the two rules above decide when to go; a right-before-left link ('=') asks no stop, only the yield;
- at an all-way stop, SUMO's order of arrival: a foe already standing at its stop line when the ego
  came to a stand before the junction goes first (SUMO's verdict does not say it: both stand); after
  its full stop the ego waits for it to move and pass, or :data:`ALLWAY_WAIT_MAX_S` from its arrival
  when it waits for the ego after all;
- a link too close to stop for at the planning deceleration (times :data:`COMMIT_BRAKE_FACTOR`) is
  committed to: the car goes on rather than braking on the junction.

Lights ('G', 'g', 'y', 'r', ...) stay the light rule's, apart from the foes and persons of a green link.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from cosim.world.state import JunctionFoe, LinkFacts

#: link states that ask for a full stop before the ego may go: SUMO's LINKSTATE_STOP 's' and
#: LINKSTATE_ALLWAY_STOP 'w' (its '=' is LINKSTATE_EQUAL, right before left: yield, no stop)
FULL_STOP_STATES = frozenset("sw")
#: a standstill this close to the stop point counts as the full stop (m)
FULL_STOP_REACHED_M = 1.5
#: braking harder than this multiple of the planning deceleration to stop for a link is not asked:
#: the car is committed to the junction
COMMIT_BRAKE_FACTOR = 1.5
#: a foe slower than this (m/s) and not yet at the conflict area is waiting itself, not coming
FOE_WAITING_MPS = 0.5
#: a waiting foe this close to the conflict area (m) is still in the way
FOE_IN_WAY_M = 1.0
#: at an all-way stop, a foe standing this close to the conflict area (m) stands at its stop line
ALLWAY_AT_LINE_M = 15.0
#: the ego waits at most this long (s) after its arrival for a foe that arrived first and does not move
#: (SUMO may see the ego first): then it goes, the coming-foe rule still holding it for a foe that moves
ALLWAY_WAIT_MAX_S = 6.0


@dataclass(frozen=True)
class RightOfWayParams:
    """Figures of the right-of-way rule, SI."""

    #: the ego stops this far before SUMO's stop line
    stop_margin_m: float = 0.5
    #: the ego's acceleration assumed when it works out how long it needs to clear the conflict area
    clear_accel_mps2: float = 1.0
    #: the ego goes only when a coming foe reaches the conflict area at least this long after the ego left it
    gap_s: float = 2.0


@dataclass(frozen=True)
class RightOfWayDecision:
    """Where to stop for the next link (inf: go) and why ('' when going)."""

    stop_distance_m: float
    reason: str
    #: the link a full stop has been made for (the caller keeps it and hands it back next tick)
    full_stop_link: str
    #: the foes and persons the ego waits for (for the log)
    waiting_for: tuple[str, ...] = ()
    #: the all-way-stop link the ego's arrival was noted for, and the foes that stood at their line then
    #: (both kept by the caller and handed back)
    arrived_link: str = ""
    arrived_first: tuple[str, ...] = ()


GO = math.inf


def time_to_clear_s(distance_m: float, v_mps: float, accel_mps2: float) -> float:
    """Time to cover ``distance_m`` from speed ``v_mps`` with constant acceleration ``accel_mps2``."""
    d = max(distance_m, 0.0)
    v = max(v_mps, 0.0)
    return (math.sqrt(v * v + 2.0 * accel_mps2 * d) - v) / accel_mps2


def foe_in_conflict(foe: JunctionFoe, v_mps: float, params: RightOfWayParams) -> bool:
    """Does this foe, which the ego must respond to, claim the conflict area before the ego could leave it?"""
    if not foe.ego_must_yield or foe.foe_exit_distance_m <= 0.0:
        return False
    if foe.foe_distance_m <= FOE_IN_WAY_M:
        return True                                 # at or in the conflict area
    if foe.foe_speed_mps < FOE_WAITING_MPS:
        return False                                # waiting at its own stop line
    foe_arrival_s = foe.foe_distance_m / foe.foe_speed_mps
    ego_clear_s = time_to_clear_s(foe.ego_exit_distance_m, v_mps, params.clear_accel_mps2)
    return foe_arrival_s < ego_clear_s + params.gap_s


def link_key(link: LinkFacts) -> str:
    return f"{link.junction_id}|{link.via_lane}"


def right_of_way(link: LinkFacts | None, v_mps: float, decel_plan_mps2: float, full_stop_link: str,
                 params: RightOfWayParams = RightOfWayParams(), arrived_link: str = "",
                 arrived_first: tuple[str, ...] = (), since_arrival_s: float = 0.0) -> RightOfWayDecision:
    """The decision for the next link.

    Kept by the caller and handed back: ``full_stop_link`` the link a full stop was made for (''),
    ``arrived_link`` and ``arrived_first`` the all-way stop the ego's arrival was noted for and the foes
    that were there first; ``since_arrival_s`` is the time since that arrival.
    """
    if link is None or not math.isfinite(link.distance_m):
        return RightOfWayDecision(GO, "", "")       # no link ahead (or on the junction): the stop is spent
    key = link_key(link)
    stop_m = link.distance_m - params.stop_margin_m
    braking_m = v_mps * v_mps / (2.0 * COMMIT_BRAKE_FACTOR * decel_plan_mps2) if decel_plan_mps2 > 0 else 0.0
    committed = stop_m < braking_m and v_mps > 0.5
    if arrived_link != key:
        arrived_link, arrived_first = "", ()
        if link.state == "w" and v_mps <= 0.05 and stop_m <= ALLWAY_AT_LINE_M:
            # the ego's arrival: who stands at the junction already goes before it
            arrived_link, since_arrival_s = key, 0.0
            arrived_first = tuple(f.foe_id for f in link.foes if f.foe_exit_distance_m > 0.0
                                  and f.foe_speed_mps < FOE_WAITING_MPS and f.foe_distance_m <= ALLWAY_AT_LINE_M)

    def decision(stop_distance_m: float, reason: str, waiting_for: tuple[str, ...] = ()) -> RightOfWayDecision:
        return RightOfWayDecision(stop_distance_m, reason, full_stop_link, waiting_for, arrived_link, arrived_first)

    if link.state in FULL_STOP_STATES and full_stop_link != key:
        if v_mps <= 0.05 and stop_m <= FULL_STOP_REACHED_M:
            full_stop_link = key                     # the full stop is made; now yield, then go
        elif not committed:
            return decision(stop_m, "stop_link")
    foes = link.foes
    if arrived_first:
        first = set(arrived_first)
        if since_arrival_s > ALLWAY_WAIT_MAX_S:    # it waits for the ego: no longer first, unless it moves
            first = {f.foe_id for f in foes if f.foe_id in first and f.foe_speed_mps >= FOE_WAITING_MPS}
            arrived_first = tuple(sorted(first))
        standing_first = tuple(f.foe_id for f in foes if f.foe_id in first and f.foe_exit_distance_m > 0.0
                               and f.foe_speed_mps < FOE_WAITING_MPS)
        if standing_first and not committed:
            return decision(stop_m, "yield", standing_first)
        # one that arrived first and drives: the ego responds to it, whatever SUMO's verdict
        foes = tuple(dataclasses.replace(f, ego_must_yield=True) if f.foe_id in first else f for f in foes)
    waiting = tuple(f.foe_id for f in foes if foe_in_conflict(f, v_mps, params))
    if waiting and not committed:
        return decision(stop_m, "yield", waiting)
    if link.crossing_person_ids and not committed:
        return decision(stop_m, "crossing_person", tuple(link.crossing_person_ids))
    return decision(GO, "")
