"""The right-of-way rule on SUMO's link facts (pure): yield to foes, full stops, persons on crossings, commitment."""

from __future__ import annotations

import math

from cosim.control.right_of_way import RightOfWayParams, foe_in_conflict, right_of_way, time_to_clear_s
from cosim.control.rules import RuleParams, TrafficRules
from cosim.world.state import EventFlags, JunctionFoe, LinkFacts

DECEL = 2.0


def foe(foe_distance_m=30.0, speed=10.0, must_yield=True, ego_exit=15.0, foe_exit=None, name="car"):
    return JunctionFoe(name, 10.0, foe_distance_m, ego_exit, foe_distance_m + 5.0 if foe_exit is None else foe_exit,
                       speed, must_yield)


def link(state="m", distance_m=20.0, foes=(), persons=()):
    return LinkFacts(state=state, distance_m=distance_m, junction_id="J", via_lane=":J_0_0", foes=tuple(foes),
                     crossing_person_ids=tuple(persons))


def test_time_to_clear():
    assert time_to_clear_s(8.0, 0.0, 1.0) == math.sqrt(16.0)
    assert time_to_clear_s(10.0, 10.0, 1.0) < 1.0
    assert time_to_clear_s(-3.0, 5.0, 1.0) == 0.0


def test_a_coming_foe_that_the_ego_must_yield_to_stops_it_at_the_line():
    d = right_of_way(link(foes=[foe(30.0, 10.0)]), v_mps=5.0, decel_plan_mps2=DECEL, full_stop_link="")
    assert d.reason == "yield" and d.stop_distance_m == 20.0 - 0.5 and d.waiting_for == ("car",)
    # SUMO says the foe yields to the ego (a priority link): go
    d = right_of_way(link("M", foes=[foe(30.0, 10.0, must_yield=False)]), 5.0, DECEL, "")
    assert math.isinf(d.stop_distance_m) and d.reason == ""


def test_a_far_or_waiting_or_gone_foe_does_not_hold_the_ego():
    p = RightOfWayParams()
    assert not foe_in_conflict(foe(200.0, 10.0), 5.0, p)          # 20 s away: the ego clears first
    assert not foe_in_conflict(foe(8.0, 0.0), 0.0, p)             # stands at its own stop line
    assert foe_in_conflict(foe(0.5, 0.0), 0.0, p)                 # stands in the conflict area
    assert not foe_in_conflict(foe(-6.0, 5.0, foe_exit=-1.0), 0.0, p)  # has left it


def test_stop_links_ask_a_full_stop_first_then_yield_then_go():
    ln = link("s", distance_m=12.0)
    d = right_of_way(ln, 6.0, DECEL, "")
    assert d.reason == "stop_link" and d.stop_distance_m == 11.5 and d.full_stop_link == ""
    d = right_of_way(link("s", distance_m=1.2), 0.0, DECEL, "")    # standing at the line: the stop is made
    assert d.full_stop_link == "J|:J_0_0" and math.isinf(d.stop_distance_m)
    d2 = right_of_way(link("s", distance_m=1.2, foes=[foe(10.0, 5.0)]), 0.0, DECEL, d.full_stop_link)
    assert d2.reason == "yield"                                   # stopped, a car coming: still wait
    assert right_of_way(None, 3.0, DECEL, d.full_stop_link).full_stop_link == ""


def test_an_all_way_stop_asks_a_full_stop_and_right_before_left_only_the_yield():
    """SUMO's link letters: 'w' all-way stop (LINKSTATE_ALLWAY_STOP), '=' right before left (LINKSTATE_EQUAL)."""
    d = right_of_way(link("w", distance_m=12.0), 6.0, DECEL, "")
    assert d.reason == "stop_link" and d.stop_distance_m == 11.5
    made = right_of_way(link("w", distance_m=1.2), 0.0, DECEL, "")
    assert made.full_stop_link == "J|:J_0_0" and math.isinf(made.stop_distance_m)
    assert right_of_way(link("w", distance_m=1.2, foes=[foe(10.0, 5.0)]), 0.0, DECEL,
                        made.full_stop_link).reason == "yield"
    assert math.isinf(right_of_way(link("=", distance_m=12.0), 6.0, DECEL, "").stop_distance_m)
    assert right_of_way(link("=", distance_m=12.0, foes=[foe(10.0, 5.0)]), 6.0, DECEL, "").reason == "yield"


def test_persons_on_a_crossing_of_the_way_hold_the_ego_even_on_green():
    d = right_of_way(link("G", persons=["ped3"]), 4.0, DECEL, "")
    assert d.reason == "crossing_person" and d.waiting_for == ("ped3",)


def test_too_close_to_stop_is_committed():
    # 2 m before the line at 8 m/s: braking would take 16/(2*1.5*2) = 2.7 m > 1.5 m: go on
    d = right_of_way(link(distance_m=2.0, foes=[foe(20.0, 10.0)], persons=["p"]), 8.0, DECEL, "")
    assert math.isinf(d.stop_distance_m)


def test_the_rules_bound_the_speed_by_the_link_and_name_it():
    rules = TrafficRules(RuleParams())
    flags = EventFlags(link=link(foes=[foe(30.0, 10.0)], distance_m=10.0))
    lims = rules.limits(0.0, flags, 0.0, 5.0, 5.0, DECEL, 0.1)
    (lim,) = [x for x in lims if x.reason == "yield"]
    assert lim.v_mps <= math.sqrt(2 * DECEL * 9.5) + 0.1 and rules.waiting_for == ("car",)
    near = EventFlags(link=link(foes=[foe(30.0, 10.0)], distance_m=0.6))
    (lim,) = [x for x in rules.limits(0.1, near, 0.0, 0.0, 0.0, DECEL, 0.1) if x.reason == "yield"]
    assert lim.v_mps == 0.0


def test_at_an_all_way_stop_a_foe_standing_there_when_the_ego_arrives_goes_first():
    from cosim.control.right_of_way import ALLWAY_WAIT_MAX_S
    p = RightOfWayParams()
    # SUMO's verdict: neither responds to the other (both stand at their lines)
    there = foe(8.0, 0.0, must_yield=False, name="there")
    # the ego comes to a stand 6 m before the line (a stop zone before it): its arrival is noted
    d = right_of_way(link("w", distance_m=6.0, foes=[there]), 0.0, DECEL, "", p)
    assert d.reason == "stop_link" and d.arrived_link == "J|:J_0_0" and d.arrived_first == ("there",)
    # at the line, the full stop made: the one that was there first goes first
    d = right_of_way(link("w", distance_m=1.2, foes=[there]), 0.0, DECEL, d.full_stop_link, p, d.arrived_link,
                     d.arrived_first, 2.0)
    assert d.reason == "yield" and d.waiting_for == ("there",) and d.full_stop_link == "J|:J_0_0"
    # it drives off: the ego responds to it whatever SUMO says, until it has left the conflict area
    moving = foe(3.0, 3.0, must_yield=False, name="there")
    d2 = right_of_way(link("w", distance_m=1.2, foes=[moving]), 0.0, DECEL, d.full_stop_link, p, d.arrived_link,
                      d.arrived_first, 3.0)
    assert d2.reason == "yield" and d2.waiting_for == ("there",)
    gone = foe(-6.0, 5.0, must_yield=False, foe_exit=-1.0, name="there")
    d3 = right_of_way(link("w", distance_m=1.2, foes=[gone]), 0.0, DECEL, d.full_stop_link, p, d.arrived_link,
                      d.arrived_first, 4.0)
    assert math.isinf(d3.stop_distance_m)
    # one that keeps standing (it waits for the ego after all): the ego goes after ALLWAY_WAIT_MAX_S
    d4 = right_of_way(link("w", distance_m=1.2, foes=[there]), 0.0, DECEL, d.full_stop_link, p, d.arrived_link,
                      d.arrived_first, ALLWAY_WAIT_MAX_S + 0.1)
    assert math.isinf(d4.stop_distance_m) and d4.arrived_first == ()
    # a foe that comes after the ego's arrival is not first (SUMO's verdict decides as at any link)
    late = right_of_way(link("w", distance_m=1.2, foes=[there]), 0.0, DECEL, "J|:J_0_0", p, "J|:J_0_0", (), 1.0)
    assert math.isinf(late.stop_distance_m)
