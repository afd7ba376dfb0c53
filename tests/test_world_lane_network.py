"""The campus net's car lanes as arrays: what they hold, sumolib's router on them, the lane offset of poses."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.world.lane_network import lane_offsets_m, load_lane_network, route_edges, routing_net

from conftest import PROJECT_ROOT


@pytest.fixture(scope="module")
def lanes():
    return load_lane_network(PROJECT_ROOT / "sumo_nets" / "campus" / "campus.net.xml")


def test_car_lanes_and_connections_with_their_internal_lanes(lanes):
    assert "r5a_2" in lanes.lane_ids and "-r5a_2" in lanes.lane_ids
    assert not any(l.startswith(":") and "_w" in l for l in lanes.lane_ids)        # no walking areas
    k = lanes.lane_ids.index("r5a_2")
    assert lanes.lane_width_m[k] == pytest.approx(2.55) and lanes.lane_speed_mps[k] == pytest.approx(8.33)
    for c in range(len(lanes.conn_dir)):
        via = lanes.via(c)
        assert len(via) >= 1 and lanes.lane_internal[via].all()
        # the internal lanes join the two lanes end to start
        a, b = lanes.shape(int(lanes.conn_from_lane[c]))[-1], lanes.shape(int(lanes.conn_to_lane[c]))[0]
        assert np.hypot(*(lanes.shape(int(via[0]))[0] - a)) < 0.5 and np.hypot(*(lanes.shape(int(via[-1]))[-1] - b)) < 0.5


def test_sumolib_routes_on_the_rebuilt_net(lanes):
    net = routing_net(lanes)
    assert route_edges(net, "r5a", "r5b", 10.0, 5.0) == ["r5a", "r5b"]
    back = route_edges(net, "r5a", "-r5a", 10.0, 30.0)
    assert back is not None and back[0] == "r5a" and back[-1] == "-r5a"


def test_lane_offset_is_the_distance_to_the_lane_of_the_car_s_direction(lanes):
    y_east = lanes.shape(lanes.lane_ids.index("r5a_2"))[0, 1]     # 148.7
    xy = np.array([[70.0, y_east], [70.0, y_east + 0.4], [70.0, y_east + 0.4]])
    off = lane_offsets_m(lanes, xy, np.array([0.0, 0.0, math.pi]))
    # east: on the eastbound lane, then 0.4 m off it; west: the westbound lane 2.6 m further north
    assert off[0] == pytest.approx(0.0, abs=1e-9) and off[1] == pytest.approx(0.4)
    y_west = lanes.shape(lanes.lane_ids.index("-r5a_2"))[0, 1]
    assert off[2] == pytest.approx(abs(y_west - (y_east + 0.4)))


def test_the_routing_net_shares_a_node_per_junction_and_routes_as_one_with_a_node_per_edge_end(lanes):
    from sumolib.net import Net

    from cosim.world.net_lanes import CAR_VCLASS

    net = routing_net(lanes)
    normal = [e for e, internal in zip(lanes.edge_ids, lanes.edge_internal) if not internal]
    assert len(net.getNodes()) < len(normal)            # two nodes an edge before
    apart = Net()                                        # every edge its own two nodes: the router ignores them
    lane_obj = {}
    for er, eid in enumerate(lanes.edge_ids):
        if not lanes.edge_internal[er]:
            edge = apart.addEdge(eid, f"from:{eid}", f"to:{eid}", 1, "", "")
            for row in lanes.lanes_of_edge(er):
                lane_obj[row] = apart.addLane(edge, float(lanes.lane_speed_mps[row]), float(lanes.lane_length_m[row]),
                                              float(lanes.lane_width_m[row]), allow=CAR_VCLASS)
    for c in range(len(lanes.conn_from_lane)):
        a, b = lane_obj[int(lanes.conn_from_lane[c])], lane_obj[int(lanes.conn_to_lane[c])]
        apart.addConnection(a.getEdge(), b.getEdge(), a, b, lanes.conn_dir[c], "", -1, -1, None, None, "M")
    routes = [(route_edges(net, a, b, 1.0, 2.0), route_edges(apart, a, b, 1.0, 2.0))
              for a in normal[::3] for b in normal[1::4]]
    assert sum(1 for r, _ in routes if r is not None and len(r) > 2) >= 20
    assert all(r == s for r, s in routes)


def test_lanes_of_edge_are_the_edge_s_rows_by_lane_index(lanes):
    assert (np.bincount(lanes.lane_edge, minlength=len(lanes.edge_ids)) > 1).any()  # some edges have two lanes
    for er in range(len(lanes.edge_ids)):
        rows = np.nonzero(lanes.lane_edge == er)[0]
        want = rows[np.argsort(lanes.lane_index[rows], kind="stable")]
        assert lanes.lanes_of_edge(er).tolist() == want.tolist()


def test_building_the_routing_net_leaves_the_garbage_collector_as_it_was(lanes):
    import gc

    assert gc.isenabled()
    routing_net(lanes)
    assert gc.isenabled()
    gc.disable()
    try:
        routing_net(lanes)
        assert not gc.isenabled()
    finally:
        gc.enable()
