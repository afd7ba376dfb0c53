"""The bridge asks a running SUMO and the cached car lanes what it needs of the net: the same answers as
sumolib's parse of the file, without holding that parse."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from cosim import paths
from cosim.lane_cache import cached_lane_network
from cosim.scenario import scenario_from_dict
from cosim.traffic import SumoBridge
from cosim.traffic.demand import crossing_walks
from cosim.traffic.link_facts import LinkWatch
from cosim.traffic.sumo_net_facts import CrossingsView, lane_matcher, trip_edges
from cosim.world.grid import OccupancyGrid
from cosim.world.net_lanes import LaneMatcher, largest_component_edges, read_net
from cosim.world.state import VehicleState

from sumo_helpers import write_grid_net_map


@pytest.fixture()
def libsumo_on():
    import libsumo

    started = []

    def start(net_file):
        libsumo.start(["sumo", "-n", str(net_file), "--no-step-log", "--no-warnings"])
        started.append(True)
        return libsumo

    yield start
    if started:
        libsumo.close()


@pytest.mark.parametrize("name", ["campus", "junctions"])
def test_sumo_answers_what_sumolib_read_from_the_file(name, libsumo_on, tmp_path, monkeypatch):
    monkeypatch.setattr(paths, "RUNS_DIR", tmp_path / "runs")
    net_file = paths.SUMO_NETS_DIR / name / f"{name}.net.xml"
    net, lanes = read_net(net_file), cached_lane_network(net_file)
    api = libsumo_on(net_file)
    # random trips: the same edges, in the same order, with the same lengths (the demand draws from them)
    big = largest_component_edges(net)
    ids, lengths = trip_edges(api, lanes)
    assert len(ids) > 10 and ids == [e.getID() for e in big]
    assert np.array_equal(lengths, [e.getLength() for e in big])
    # persons crossing: the same sidewalk pairs
    view = CrossingsView(api)
    walks = view.crossing_walks()
    assert len(walks) >= 5 and walks == crossing_walks(net)
    # the ego's route along a grid plan: the same segments
    a, b = LaneMatcher(net), lane_matcher(lanes)
    assert a.edge_ids == b.edge_ids and np.array_equal(a.a, b.a) and np.array_equal(a.b, b.b)
    assert np.array_equal(a.owner, b.owner)
    # the link watch finds the same crossings on every internal car lane
    by_net, by_sumo = LinkWatch(api, net), LinkWatch(api, view)
    vias = [lane for lane, internal in zip(lanes.lane_ids, lanes.lane_internal) if internal]
    found = [by_net._crossings(v) for v in vias]
    assert sum(1 for f in found if f) >= 10
    assert found == [by_sumo._crossings(v) for v in vias]


def test_starting_the_bridge_holds_no_parse_of_the_net(tmp_path, monkeypatch):
    """Python's allocations while the bridge starts on a 1.5 km street grid: a small part of what parsing the
    net with sumolib takes (SUMO's own memory is C++, not counted by tracemalloc on either side)."""
    monkeypatch.setattr(paths, "RUNS_DIR", tmp_path / "runs")
    map_dir = write_grid_net_map(tmp_path, "streets", blocks=15, block_m=100.0, resolution_m=1.0)
    net_file = tmp_path / "sumo_nets" / "streets" / "streets.net.xml"
    grid, lanes = OccupancyGrid.load(map_dir), cached_lane_network(net_file)
    start = lanes.shape(lanes.lane_ids.index("A0A1_0"))
    heading = float(np.arctan2(*(start[1] - start[0])[::-1]))
    sc = scenario_from_dict({"traffic": {"vehicles_per_hour": 600.0, "persons_per_hour": 0.0}})

    def run_bridge() -> None:
        with SumoBridge(net_file, grid, sc, lanes=lanes) as bridge:
            bridge.start(start, VehicleState(x=float(start[0, 0]), y=float(start[0, 1]), theta=heading),
                         route_edges=["A0A1"])
            for _ in range(20):
                bridge.step()
            assert bridge.ego_route[0] == "A0A1"

    run_bridge()  # the imports a first start makes are not what is measured
    read_net(net_file)
    tracemalloc.start()
    try:
        net = read_net(net_file)
        parse_mb = tracemalloc.get_traced_memory()[1] / 1e6
        del net
        tracemalloc.reset_peak()
        base = tracemalloc.get_traced_memory()[0]
        run_bridge()
        bridge_mb = (tracemalloc.get_traced_memory()[1] - base) / 1e6
    finally:
        tracemalloc.stop()
    assert parse_mb > 8.0, parse_mb                       # the parse the bridge no longer makes (~20 MB here)
    assert bridge_mb < 0.25 * parse_mb, (bridge_mb, parse_mb)


def test_sumo_loads_first_and_the_bridge_starts_on_it(tmp_path, monkeypatch):
    """The master loads SUMO while guidance plans (``load``), then starts the bridge on it (``start``)."""
    from cosim.traffic import SumoError

    monkeypatch.setattr(paths, "RUNS_DIR", tmp_path / "runs")
    map_dir = write_grid_net_map(tmp_path, "streets", blocks=2, block_m=100.0, resolution_m=1.0)
    net_file = tmp_path / "sumo_nets" / "streets" / "streets.net.xml"
    grid, lanes = OccupancyGrid.load(map_dir), cached_lane_network(net_file)
    start = lanes.shape(lanes.lane_ids.index("A0A1_0"))
    state = VehicleState(x=float(start[0, 0]), y=float(start[0, 1]), theta=float(np.pi / 2))
    bridge = SumoBridge(net_file, grid, scenario_from_dict({}), lanes=lanes)
    try:
        bridge.load()
        assert bridge.api.simulation.isLoaded()
        with pytest.raises(SumoError, match="not running"):
            bridge.step()                      # loaded is not started: no demand, no ego yet
        bridge.load()                          # idempotent
        bridge.start(start, state, route_edges=["A0A1"])
        assert bridge.ego_route[0] == "A0A1" and bridge.step().time_s == pytest.approx(0.1)
        with pytest.raises(SumoError, match="already started"):
            bridge.start(start, state, route_edges=["A0A1"])
    finally:
        bridge.close()
    bridge.start(start, state, route_edges=["A0A1"])   # a closed bridge starts again, as before
    assert bridge.step().time_s == pytest.approx(0.1)
    bridge.close()
