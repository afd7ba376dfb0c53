"""Contacts by kind in a real run (real SUMO, FMU, in-process nodes): the episode list, counts, SUMO's judge."""

from __future__ import annotations

import json

import pytest

from cosim.master import run_scenario
from cosim.scenario import load_scenario

from test_master_loop import quick, scenario_copy


def test_a_kidnap_onto_the_road_edge_is_one_road_edge_contact(tmp_path):
    # the track's west straight is 7 m wide round x = 15: at x = 11.9 the car's left side is off the road
    scn = scenario_copy(tmp_path, "track_basic", events={"kidnap": [{"time_s": 3.0, "to": [11.9, 80.0],
                                                                      "heading_deg": 90.0}]})
    res = run_scenario(load_scenario(scn), scn.parent, quick(transport="inprocess", out=tmp_path / "run",
                                                              max_ticks=60))
    s = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert s == json.loads(json.dumps(res.summary, default=str))
    assert s["collisions"] >= 1 and len(s["contacts"]) == s["collisions"]
    first = s["contacts"][0]
    assert first["kind"] == "road_edge" and first["other_id"] == "" and first["tick"] == 30
    assert first["x_m"] == pytest.approx(11.9) and first["y_m"] == pytest.approx(80.0)
    assert s["contacts_by_kind"]["road_edge"] == s["collisions"]
    assert s["contacts_by_kind"]["vehicle"] == 0 and s["contacts_by_kind"]["person"] == 0
    # SUMO ran (the track has a net) and saw no ego collision: no other vehicle on the track
    assert s["sumo_ego_collisions"] == {"count": 0, "as_collider": 0, "events": []}
