"""Seeded demand and scripted pedestrians (pure, no SUMO)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.scenario import PedestrianEvent
from cosim.traffic.demand import PoissonArrivals, ScriptedPedestrian, crossing_walks
from cosim.world.net_lanes import read_net


def test_poisson_arrivals_have_the_asked_rate_and_repeat_with_the_seed():
    a = PoissonArrivals(720.0, np.random.default_rng(5))
    counts = [a.due(t) for t in np.arange(0.1, 3600.0, 0.1)]
    assert sum(counts) == pytest.approx(720, rel=0.1)
    b = PoissonArrivals(720.0, np.random.default_rng(5))
    assert [b.due(t) for t in np.arange(0.1, 3600.0, 0.1)] == counts
    assert PoissonArrivals(0.0, np.random.default_rng(5)).due(1e9) == 0


def test_scripted_pedestrian_walks_its_distance_in_its_duration():
    ev = PedestrianEvent(start=(10.0, 5.0), heading_deg=180.0, start_time_s=30.0, duration_s=5.0, distance_m=20.0)
    p = ScriptedPedestrian.from_event("w", ev)
    assert p.speed_mps == pytest.approx(4.0)
    assert not p.active(29.9) and p.active(30.0) and p.active(35.0) and not p.active(35.1)
    assert p.position(30.0) == pytest.approx((10.0, 5.0))
    assert p.position(32.5) == pytest.approx((0.0, 5.0), abs=1e-9)
    assert p.position(35.0) == pytest.approx((-10.0, 5.0), abs=1e-9)
    assert math.degrees(p.heading_rad) == pytest.approx(180.0)


def test_crossing_walks_pair_the_sidewalks_on_both_sides(tmp_path):
    from sumo_helpers import write_crossroads_osm
    from cosim.world.osm import import_osm

    r = import_osm(write_crossroads_osm(tmp_path), "x", resolution_m=0.5, out_root=tmp_path / "out")
    net = read_net(r.net_file)
    walks = crossing_walks(net)
    n_cross = sum(1 for e in net.getEdges(withInternal=True) if e.getFunction() == "crossing")
    assert len(walks) == n_cross
    for w in walks:
        a, b = net.getEdge(w.from_edge), net.getEdge(w.to_edge)
        assert any(l.allows("pedestrian") for l in a.getLanes()) and any(l.allows("pedestrian") for l in b.getLanes())
        assert w.from_length_m == pytest.approx(a.getLength()) and w.to_length_m == pytest.approx(b.getLength())
