"""Checkpoints people can write: world metres, lat/lon, a SUMO edge or lane position; headings left out
take the lane's direction, given ones (0 included) are kept; errors name the field. On the shipped
campus (georeferenced, with a net)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.report.scenario_check import resolve_scenario_route
from cosim.run_identity import run_id_for
from cosim.scenario import (LaneCheckpoint, LatLonCheckpoint, ScenarioError, XYCheckpoint, load_scenario,
                            scenario_from_dict, scenario_to_dict)
from cosim.world.georef import world_to_latlon
from cosim.world.grid import OccupancyGrid
from cosim.world.lane_network import load_lane_network

from conftest import PROJECT_ROOT

CAMPUS = PROJECT_ROOT / "maps" / "campus"
NET = PROJECT_ROOT / "sumo_nets" / "campus" / "campus.net.xml"


def scenario(route: dict, **top):
    return scenario_from_dict({"map": str(CAMPUS), "route": route, **top})


def resolve(sc):
    return resolve_scenario_route(sc, None)


def test_each_format_is_chosen_by_its_keys():
    sc = scenario({"checkpoints": [[60.0, 147.5], {"x": 100.0, "y": 147.5}, {"lat": 38.736, "lon": -9.139},
                                   {"edge": "-r3a", "pos_m": 10.0, "heading_deg": 0.0}]})
    kinds = [type(cp) for cp in sc.route.checkpoints]
    assert kinds == [tuple, XYCheckpoint, LatLonCheckpoint, LaneCheckpoint]
    assert not sc.route.resolved


@pytest.mark.parametrize("checkpoint, needles", [
    ({"lat": 38.7, "x": 3.0}, ["route.checkpoints.1:", "a checkpoint is one of", "got keys lat, x"]),
    ({"lat": 95.0, "lon": 0.0}, ["route.checkpoints.1.lat", "less than or equal to 90"]),
    ({"x": 1.0}, ["route.checkpoints.1.y", "Field required"]),
    ({"x": 1.0, "y": 2.0, "z": 3.0}, ["route.checkpoints.1.z", "unknown field"]),
    ({"edge": "e", "lane": "e_0", "pos_m": 1.0}, ["route.checkpoints.1:", "one of edge or lane", "not both"]),
    ({"edge": "e", "pos_m": -1.0}, ["route.checkpoints.1.pos_m", "greater than or equal to 0"]),
    ([1.0, 2.0, 3.0], ["route.checkpoints.1:", "at most 2 items"]),
])
def test_a_bad_checkpoint_names_its_field(checkpoint, needles):
    with pytest.raises(ScenarioError) as e:
        scenario({"checkpoints": [[60.0, 147.5], checkpoint]})
    for n in needles:
        assert n in str(e.value), (n, str(e.value))


def test_headings_only_at_the_ends_and_once():
    with pytest.raises(ScenarioError, match=r"route.checkpoints\[1\].heading_deg: only the start and the goal"):
        scenario({"checkpoints": [[60.0, 147.5], {"x": 100.0, "y": 147.5, "heading_deg": 0.0}, [190.0, 260.0]]})
    with pytest.raises(ScenarioError, match=r"route.checkpoints\[0\].heading_deg and route.start_heading_deg"):
        scenario({"checkpoints": [{"x": 60.0, "y": 147.5, "heading_deg": 0.0}, [190.0, 260.0]],
                  "start_heading_deg": 0.0})


def test_an_old_style_scenario_is_unchanged_by_resolving_and_keeps_its_run_id():
    sc = load_scenario("campus_lights_stops")
    assert sc.route.resolved
    assert resolve(sc) is sc
    d = scenario_to_dict(sc)["route"]
    assert d == {"checkpoints": [[60.0, 147.5], [260.0, 200.0], [190.0, 260.0]],
                 "start_heading_deg": 0.0, "end_heading_deg": 180.0}


def test_left_out_headings_are_the_lanes_and_an_explicit_zero_is_kept():
    # (60, 147.5) lies in the eastbound lane of the south avenue, (190, 260) in the westbound one of the north
    sc = resolve(scenario({"checkpoints": [[60.0, 146.0], [190.0, 260.0]]}))
    assert sc.route.resolved
    assert sc.route.start_heading_deg == pytest.approx(0.0, abs=1.0)
    assert abs(math.remainder(sc.route.end_heading_deg - 180.0, 360.0)) < 1.0
    kept = resolve(scenario({"checkpoints": [[60.0, 146.0], [190.0, 260.0]], "end_heading_deg": 0.0}))
    assert kept.route.end_heading_deg == 0.0
    own = resolve(scenario({"checkpoints": [[60.0, 146.0], {"x": 190.0, "y": 260.0, "heading_deg": 0.0}]}))
    assert own.route.end_heading_deg == 0.0 and own.route.checkpoints[-1] == (190.0, 260.0)


def test_lat_lon_goes_through_the_maps_georeference():
    grid = OccupancyGrid.load(CAMPUS)
    lat, lon = world_to_latlon(grid.georeference, np.array([100.0, 146.0]))
    sc = resolve(scenario({"checkpoints": [{"lat": float(lat), "lon": float(lon)}, [190.0, 260.0]],
                           "end_heading_deg": 180.0}))
    assert np.allclose(sc.route.checkpoints[0], (100.0, 146.0), atol=1e-6)
    assert sc.route.start_heading_deg == pytest.approx(0.0, abs=1.0)


def test_edge_and_lane_positions_are_on_the_lane_centre_with_its_heading():
    lanes = load_lane_network(NET)
    row = lanes.lane_ids.index("-r3a_1")         # the rightmost car lane of edge -r3a, northbound
    shape = lanes.shape(row)
    sc = resolve(scenario({"checkpoints": [{"edge": "-r3a", "pos_m": 20.0}, {"lane": "-r3a_2", "pos_m": 40.0}]}))
    (x0, y0), (x1, y1) = sc.route.checkpoints
    assert x0 == pytest.approx(shape[0, 0], abs=1e-6)
    assert y0 == pytest.approx(shape[0, 1] + 20.0 * (shape[-1, 1] - shape[0, 1]) / lanes.lane_length_m[row], abs=1e-6)
    assert x1 == pytest.approx(lanes.shape(lanes.lane_ids.index("-r3a_2"))[0, 0], abs=1e-6)
    assert sc.route.start_heading_deg == pytest.approx(90.0, abs=0.5)
    assert sc.route.end_heading_deg == pytest.approx(90.0, abs=0.5)


@pytest.mark.parametrize("checkpoint, needles", [
    ({"edge": "nowhere", "pos_m": 1.0}, ["route.checkpoints[0].edge", "'nowhere' is not an edge"]),
    ({"lane": "-r3a_9", "pos_m": 1.0}, ["route.checkpoints[0].lane", "not a car lane"]),
    ({"edge": "-r3a", "pos_m": 500.0}, ["route.checkpoints[0].pos_m", "beyond the end of lane '-r3a_1'", "47.40 m long"]),
])
def test_a_lane_position_that_is_not_on_the_net_names_its_field(checkpoint, needles):
    with pytest.raises(ScenarioError) as e:
        resolve(scenario({"checkpoints": [checkpoint, [190.0, 260.0]], "end_heading_deg": 180.0}))
    for n in needles:
        assert n in str(e.value), (n, str(e.value))


def test_a_heading_left_out_far_from_every_lane_is_an_error_naming_it(tmp_path):
    with pytest.raises(ScenarioError, match=r"route.start_heading_deg: left out, so it is the direction of the lane"):
        resolve(scenario({"checkpoints": [[100.0, 100.0], [190.0, 260.0]], "end_heading_deg": 180.0}))


def test_a_map_without_a_net_needs_the_headings(tmp_path):
    import shutil

    shutil.copytree(CAMPUS, tmp_path / "maps" / "bare")
    sc = scenario_from_dict({"map": str(tmp_path / "maps" / "bare"), "route": {"checkpoints": [[60.0, 146.0], [190.0, 260.0]]}})
    with pytest.raises(ScenarioError, match="has no SUMO net; give it"):
        resolve(sc)


def test_the_run_id_is_that_of_the_same_route_written_in_world_metres():
    lanes = load_lane_network(NET)
    shape = lanes.shape(lanes.lane_ids.index("-r3a_1"))
    new = scenario({"checkpoints": [{"edge": "-r3a", "pos_m": 0.0}, [190.0, 260.0]], "end_heading_deg": 180.0})
    old = scenario({"checkpoints": [[float(shape[0, 0]), float(shape[0, 1])], [190.0, 260.0]],
                    "start_heading_deg": resolve(new).route.start_heading_deg, "end_heading_deg": 180.0})
    assert run_id_for(new, None) == run_id_for(old, None)


def test_a_run_of_a_lat_lon_route_without_headings_starts_along_its_lane(tmp_path):
    from cosim.master import RunOptions, run_scenario

    grid = OccupancyGrid.load(CAMPUS)
    lat, lon = world_to_latlon(grid.georeference, np.array([60.0, 146.0]))
    sc = scenario({"checkpoints": [{"lat": float(lat), "lon": float(lon)}, {"edge": "-r2aab", "pos_m": 20.0}]},
                  simulation={"end_time_s": 3.0})
    result = run_scenario(sc, None, RunOptions(transport="inprocess", out=tmp_path / "run", plots=False,
                                               animation=False, progress=False))
    s = result.summary
    assert s["ticks"] == 30 and s["collisions"] == 0
    assert s["plan"]["initial_orientation_error_deg"] < 1.0
    # the run folder holds the route as run: world metres, both headings (the lanes')
    ran = load_scenario(tmp_path / "run" / "scenario.toml")
    assert ran.route.resolved
    assert np.allclose(ran.route.checkpoints[0], (60.0, 146.0), atol=1e-6)
    assert ran.route.start_heading_deg == pytest.approx(0.0, abs=1.0)
    assert ran.route.end_heading_deg == pytest.approx(180.0, abs=0.5)
    assert s["run_id"] == run_id_for(sc, None)


def test_cosim_plan_takes_a_route_in_lane_positions(tmp_path, monkeypatch, capsys):
    import json

    from conftest import run_cli

    p = tmp_path / "lanes.toml"
    p.write_text(f'map = "{CAMPUS}"\n[route]\ncheckpoints = [{{edge = "-r3a", pos_m = 5.0}}, '
                 '{edge = "-r2aab", pos_m = 20.0}]\n')
    code, out, err = run_cli(monkeypatch, capsys, "plan", str(p), "--json")
    assert code == 0, err
    m = json.loads(out)
    assert m["on_road"] and m["initial_orientation_error_deg"] < 1.0 and m["final_orientation_error_deg"] < 1.0
    p.write_text(p.read_text().replace('"-r2aab"', '"no_such_edge"'))
    code, _, err = run_cli(monkeypatch, capsys, "plan", str(p))
    assert code == 2 and str(p) in err and "route.checkpoints[1].edge: 'no_such_edge'" in err
