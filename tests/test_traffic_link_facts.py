"""The ego's next-link facts cost SUMO no more calls near a link than far from one, and stay SUMO's answer.

A 3 x 3 netgenerate grid (two lanes a direction, every junction signalised), real SUMO through the bridge:
the ego drives east on A1B1 up to the stop line of the centre junction B1 and stands there for a whole
light cycle. Each tick the facts the bridge gathered are compared with what SUMO itself answers for the
ego (its link list, its lane position), and the libsumo calls made inside each step are counted.
"""

from __future__ import annotations

import collections

import numpy as np
import pytest

from cosim.scenario import scenario_from_dict
from cosim.traffic import SumoBridge
from cosim.traffic import bridge as bridge_module
from cosim.traffic.link_facts import LINK_LOOKAHEAD_M
from cosim.world.grid import OccupancyGrid
from cosim.world.sumo_import import import_net
from cosim.world.state import VehicleState

from sumo_helpers import grid_net

#: rear axle to the car's front (wheelbase + front overhang of the default car)
FRONT_OFFSET_M = 2.8
STRAIGHT = ["A1B1", "B1C1"]
RIGHT_TURN = ["A1B1", "B1B0"]


class CountedSumo:
    """libsumo with every call of its domains counted (``calls``: 'domain.function' -> count)."""

    __name__ = "libsumo"
    DOMAINS = ("vehicle", "lane", "edge", "person", "simulation", "trafficlight", "route", "junction",
               "vehicletype")

    def __init__(self):
        import libsumo

        self._sumo = libsumo
        self.calls: collections.Counter = collections.Counter()

    def __getattr__(self, name):
        value = getattr(self._sumo, name)
        return _CountedDomain(name, value, self.calls) if name in self.DOMAINS else value


class _CountedDomain:
    def __init__(self, name, domain, calls):
        self._name, self._domain, self._calls = name, domain, calls

    def __getattr__(self, name):
        function = getattr(self._domain, name)
        key, calls = f"{self._name}.{name}", self._calls

        def counted(*args, **kwargs):
            calls[key] += 1
            return function(*args, **kwargs)
        return counted


@pytest.fixture(scope="module")
def lit_grid(tmp_path_factory):
    folder = tmp_path_factory.mktemp("lit_grid")
    m = import_net(grid_net(folder / "lit.net.xml", car_lanes=2), "lit", resolution_m=0.5, out_root=folder / "out")
    return m.net_file, OccupancyGrid.load(m.map_dir)


@pytest.fixture
def counted_bridge(lit_grid, monkeypatch):
    """A started bridge on the lit grid whose SUMO calls are counted; the ego's rear axle at x = 15 m on A1B1_1."""
    net_file, grid = lit_grid
    sumo = CountedSumo()
    monkeypatch.setattr(bridge_module.SumoBridge, "_open_api", lambda self: sumo)
    sc = scenario_from_dict({"traffic": {"vehicles_per_hour": 0, "persons_per_hour": 0}})
    with SumoBridge(net_file, grid, sc) as b:
        b.load()
        lane_y = {i: float(np.mean([p[1] for p in sumo.lane.getShape(f"A1B1_{i}")])) for i in (1, 2)}
        b.start(np.array([[15.0, lane_y[1]], [190.0, lane_y[1]]]),
                VehicleState(x=15.0, y=lane_y[1], theta=0.0, v=5.0), route_edges=STRAIGHT)
        yield b, sumo, lane_y


def counted_step(b, sumo):
    """One bridge step: (its snapshot, the libsumo calls made inside it)."""
    before = collections.Counter(sumo.calls)
    snap = b.step()
    return snap, sumo.calls - before


def sumo_says(api):
    """What SUMO answers for the ego's next link, asked directly: (state, internal lane, distance) or None."""
    lane = api.vehicle.getLaneID("ego")
    if not lane or lane.startswith(":"):
        return None
    distance_m = api.lane.getLength(lane) - api.vehicle.getLanePosition("ego")
    links = api.vehicle.getNextLinks("ego")
    if distance_m > LINK_LOOKAHEAD_M or not links or not links[0][4]:
        return None
    return links[0][5], links[0][4], distance_m


def facts_of(snap):
    f = snap.ego_link
    return None if f is None else (f.state, f.via_lane, f.distance_m)


def test_near_a_light_the_link_list_is_asked_once_and_the_letter_follows_the_light(counted_bridge):
    b, sumo, lane_y = counted_bridge
    stop_x = float(sumo.lane.getShape("A1B1_1")[-1][0]) - FRONT_OFFSET_M - 0.5   # rear axle standing at the line
    x, far_calls, near_calls, states = 15.0, [], [], []
    for _ in range(1000):                     # 12 s to the line, then a whole cycle (90 s) standing there
        snap, calls = counted_step(b, sumo)
        said = sumo_says(sumo)
        assert facts_of(snap) == said         # SUMO's own answer, tick by tick
        (far_calls if said is None else near_calls).append(calls)
        if said is not None:
            states.append(said[0])
        x = min(stop_x, x + 0.5)
        b.move_ego(VehicleState(x=x, y=lane_y[1], theta=0.0, v=5.0 if x < stop_x else 0.0))
    assert len(far_calls) > 20 and len(near_calls) > 900
    assert {"r", "G"} <= set(states)          # the light went red and green while the ego stood at it
    # the link list once for the lane; every other tick near the link costs what a tick far from it costs
    assert sum(c["vehicle.getNextLinks"] for c in near_calls) == 1
    assert near_calls[0]["vehicle.getNextLinks"] == 1
    far_cost = max(sum(c.values()) for c in far_calls)
    assert max(sum(c.values()) for c in near_calls[1:]) <= far_cost
    assert all(c["vehicle.getIDCount"] == 0 for c in far_calls + near_calls)   # road users from the departures


def test_a_new_route_a_new_lane_and_a_new_insertion_each_ask_for_the_link_again(counted_bridge):
    b, sumo, lane_y = counted_bridge

    def drive(lane_index, ticks, x0=60.0):
        seen = []
        for k in range(ticks):
            b.move_ego(VehicleState(x=x0 + 0.2 * k, y=lane_y[lane_index], theta=0.0, v=2.0))
            snap, calls = counted_step(b, sumo)
            assert facts_of(snap) == sumo_says(sumo) and snap.ego_link is not None
            seen.append((snap.ego_link.via_lane, calls["vehicle.getNextLinks"]))
        return seen

    straight = drive(1, 5)
    via_straight = straight[-1][0]
    assert sum(n for _, n in straight) <= 1
    assert b.replace_ego_route(RIGHT_TURN)
    right = drive(1, 5, x0=61.0)
    assert right[0][1] == 1 and sum(n for _, n in right) == 1        # asked again once, for the new route
    assert {v for v, _ in right} == {right[0][0]} and right[0][0] != via_straight
    assert b.replace_ego_route(STRAIGHT)
    other_lane = drive(2, 5, x0=62.0)                                 # the left lane: its own link
    assert sum(n for _, n in other_lane) == 1 and other_lane[-1][0] not in (via_straight, right[0][0])
    sumo.vehicle.remove("ego")                                        # SUMO drops the ego; it is put back
    b.step()
    again = drive(2, 5, x0=63.0)
    assert again[-1][0] == other_lane[-1][0] and sum(n for _, n in again) == 1
    # a step over to the oncoming lane, more than the look-ahead from its end: moveToXY leaves the ego on an
    # edge off its route, and SUMO gives it a route of that edge alone; back on A1B1, another one of A1B1 alone
    west_y = float(np.mean([p[1] for p in sumo.lane.getShape("B1A1_1")]))
    b.move_ego(VehicleState(x=80.0, y=west_y, theta=np.pi, v=0.0))
    snap, _ = counted_step(b, sumo)
    assert snap.ego_link is None and sumo.vehicle.getRoute("ego") == ("B1A1",)
    b.move_ego(VehicleState(x=64.0, y=lane_y[2], theta=0.0, v=0.0))
    snap, calls = counted_step(b, sumo)
    assert sumo.vehicle.getRoute("ego") == ("A1B1",)
    assert calls["vehicle.getNextLinks"] == 1 and facts_of(snap) == sumo_says(sumo)
