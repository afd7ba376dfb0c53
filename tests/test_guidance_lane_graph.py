"""The lane graph's arrays (built once per net and car): the same numbers as each lane's own polyline gives."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.guidance.lane_route import LaneGraph
from cosim.world.lane_network import load_lane_network
from cosim.world.polyline import arc_length, segment_lengths

from conftest import PROJECT_ROOT


@pytest.mark.parametrize("net", ["campus", "junctions", "track"])   # the track has lanes of 8 segments and more
def test_segment_arrays_and_shape_lengths_match_each_lane_bit_for_bit(net):
    lanes = load_lane_network(PROJECT_ROOT / "sumo_nets" / net / f"{net}.net.xml")
    g = LaneGraph(lanes, 5.0)
    lengths = [float(segment_lengths(lanes.shape(k)).sum()) for k in range(len(lanes.lane_ids))]
    assert g.shape_length_m.tolist() == lengths
    a, b, s0, owner = [], [], [], []
    for row in np.nonzero(~lanes.lane_internal)[0]:
        shp = lanes.shape(row)
        if len(shp) >= 2:
            a.append(shp[:-1]), b.append(shp[1:]), s0.append(arc_length(shp)[:-1])
            owner.append(np.full(len(shp) - 1, row))
    assert np.array_equal(g.seg_a, np.concatenate(a)) and np.array_equal(g.seg_b, np.concatenate(b))
    assert np.array_equal(g.seg_s0, np.concatenate(s0)) and np.array_equal(g.seg_lane, np.concatenate(owner))
    conns_from: dict[int, list[int]] = {}
    for c in np.nonzero(g.connection_usable)[0]:
        conns_from.setdefault(int(lanes.conn_from_lane[c]), []).append(int(c))
    assert g.conns_from == conns_from
