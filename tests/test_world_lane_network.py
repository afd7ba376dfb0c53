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
