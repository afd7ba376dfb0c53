"""Real runs on maps imported from SUMO's own material: a configuration's demand is the traffic (on top of
the scenario's), and a left-hand net is driven on the left, in its lane."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from cosim.master import RunOptions, run_scenario
from cosim.run_identity import run_id_for
from cosim.scenario import scenario_from_dict
from cosim.world.sumo_import import import_net, import_sumocfg
from cosim.world.sumo_material import load_sumo_material

from sumo_helpers import grid_demand, grid_net, side_offsets_m, write_sumocfg

def quick(out, **kw) -> RunOptions:
    return RunOptions(transport="inprocess", out=out, progress=False, plots=False, animation=False, **kw)


def traffic_poses(others: list):
    """A tick observer appending (x, y, heading, speed) of every SUMO vehicle, each tick, to ``others``."""

    def watch(master, tick, phase):
        snap = master.snapshot
        if phase == "traffic" and len(snap.vehicle_ids):
            fp = np.asarray(snap.vehicle_footprints)
            front, rear = 0.5 * (fp[:, 0] + fp[:, 1]), 0.5 * (fp[:, 2] + fp[:, 3])
            mid, d = 0.5 * (front + rear), front - rear
            others.extend(zip(mid[:, 0], mid[:, 1], np.arctan2(d[:, 1], d[:, 0]), snap.vehicle_speed))
    return watch


def scenario(map_dir, checkpoints, start_deg, end_deg, **sections):
    return scenario_from_dict({"name": "sumo_material", "map": str(map_dir),
                               "route": {"checkpoints": checkpoints, "start_heading_deg": start_deg,
                                         "end_heading_deg": end_deg},
                               "simulation": {"end_time_s": 150.0, **sections.pop("simulation", {})}, **sections})


@pytest.fixture(scope="module")
def cfg_map(tmp_path_factory):
    """A configuration made with SUMO's tools: netgenerate grid, randomTrips cars and walkers, a TLS program."""
    folder = grid_demand(tmp_path_factory.mktemp("sumocfg"))
    return import_sumocfg(write_sumocfg(folder), "demo", out_root=folder / "out")


def test_a_configurations_vehicles_and_persons_are_the_traffic_and_the_ego_reaches_its_goal(cfg_map, tmp_path):
    # east along the middle road through the signalised centre junction B1, with the scenario's own demand on top
    sc = scenario(cfg_map.map_dir, [[20.0, 98.4], [180.0, 98.4]], 0.0, 0.0,
                  traffic={"vehicles_per_hour": 300.0}, simulation={"seed": 7, "dt_s": 0.1})
    seen_vehicles: set[str] = set()
    seen_persons: set[str] = set()
    sumo_view: dict[str, object] = {}

    def watch(master, tick, phase):
        if phase != "traffic":
            return
        seen_vehicles.update(master.snapshot.vehicle_ids)
        seen_persons.update(master.snapshot.person_ids)
        if tick == 0:
            api = master.bridge.api
            sumo_view.update(dt=api.simulation.getDeltaT(), program=api.trafficlight.getProgram("B1"))

    res = run_scenario(sc, tmp_path, quick(tmp_path / "run", tick_observer=watch))
    s = res.summary
    assert res.reached_goal and s["collisions"] == 0 and s["contacts"] == []
    assert s["lane_offset_rms_m"] < 0.2
    config_cars = {v for v in seen_vehicles if v.startswith("cfgcar")}
    config_walkers = {p for p in seen_persons if p.startswith("cfgped")}
    scenario_cars = {v for v in seen_vehicles if v.startswith("veh")}
    assert len(config_cars) >= 5 and len(config_walkers) >= 2, (seen_vehicles, seen_persons)
    assert scenario_cars, seen_vehicles             # the scenario's own demand, on top of the configuration's
    assert sumo_view == {"dt": pytest.approx(0.1), "program": "cfg"}  # dt_s wins; the config's TLS program runs
    sumo_options = (tmp_path / "run" / "sumo" / "sumo_tripinfo.xml").read_text().split("-->")[0]  # its header
    assert '<seed value="7"/>' in sumo_options and '<step-length value="0.1"/>' in sumo_options
    assert '<seed value="42"/>' not in sumo_options and '<step-length value="0.5"/>' not in sumo_options
    # the run id is the hash of what SUMO loads: a changed route file is another run
    material = load_sumo_material(cfg_map.net_file)
    before = run_id_for(sc, tmp_path)
    assert s["run_id"] == before
    route = material.folder / material.route_files[0]
    saved = route.read_bytes()
    try:
        route.write_bytes(saved.replace(b'depart="0.00"', b'depart="1.00"', 1))
        assert route.read_bytes() != saved and run_id_for(sc, tmp_path) != before
    finally:
        route.write_bytes(saved)
    assert run_id_for(sc, tmp_path) == before
    # and the right-hand grid is driven on the right: the side check below tells the sides apart
    log = np.genfromtxt(tmp_path / "run" / "log.csv", delimiter=",", names=True, usecols=(2, 3, 4, 6))
    side = side_offsets_m(cfg_map.net_file, np.column_stack([log["x_m"], log["y_m"]]), log["theta_rad"], log["v_mps"])
    assert len(side) > 100 and np.all(side < -1.0) and np.all(side > -2.2)


@pytest.fixture(scope="module")
def left_map(tmp_path_factory):
    folder = tmp_path_factory.mktemp("lefthand")
    net = grid_net(folder / "left.net.xml", "--lefthand")
    return import_net(net, "left", out_root=folder / "out")


def test_a_left_hand_net_is_driven_on_the_left_in_lane_through_both_turns(left_map, tmp_path):
    assert left_map.traffic_side.lefthand
    # east on the middle road (its eastbound lane north of the axis), the far-side turn (right, across the
    # oncoming lane) at B1 south, the near-side turn (left) at B0 east: y = +1.6 is the eastbound lane there;
    # SUMO's own cars and walkers about
    sc = scenario(left_map.map_dir, [[20.0, 101.6], [101.6, 50.0], [180.0, 1.6]], 0.0, 0.0,
                  traffic={"vehicles_per_hour": 300.0, "persons_per_hour": 200.0})
    others: list[tuple[float, float, float, float]] = []  # SUMO vehicles: x, y, heading, speed
    res = run_scenario(sc, tmp_path, quick(tmp_path / "run", tick_observer=traffic_poses(others)))
    s = res.summary
    assert res.reached_goal and s["collisions"] == 0 and s["contacts"] == [], s["contacts"]
    assert s["lane_offset_rms_m"] < 0.15 and s["lane_offset_max_m"] < 0.5
    assert s["plan"]["distance_m"] == pytest.approx(262.0, abs=8.0)
    log = np.genfromtxt(tmp_path / "run" / "log.csv", delimiter=",", names=True, usecols=(2, 3, 4, 6))
    side = side_offsets_m(left_map.net_file, np.column_stack([log["x_m"], log["y_m"]]), log["theta_rad"],
                          log["v_mps"])
    assert len(side) > 150 and np.all(side > 1.0) and np.all(side < 2.2)  # on the left of the axis, in lane
    assert abs(float(np.median(side)) - 1.6) < 0.1
    # and SUMO's traffic keeps left too
    o = np.asarray(others[::10], float)
    traffic_side = side_offsets_m(left_map.net_file, o[:, :2], o[:, 2], o[:, 3])
    assert len(traffic_side) > 50 and np.median(traffic_side) == pytest.approx(1.6, abs=0.1)
    assert np.mean(traffic_side > 1.0) > 0.95
    shutil.rmtree(tmp_path / "run")


def test_on_a_two_lane_left_hand_road_the_car_changes_to_the_inner_lane_for_the_far_side_turn(tmp_path):
    """Left-hand, two car lanes each way: lane 1 (outer, y = 104.8) goes straight or left, lane 2 (inner,
    next to the axis, y = 101.6) straight or right. Turning right at B1 the car moves in to lane 2 first."""
    net = grid_net(tmp_path / "left2.net.xml", "--lefthand", car_lanes=2)
    m = import_net(net, "left2", out_root=tmp_path / "out")
    sc = scenario(m.map_dir, [[15.0, 104.8], [104.8, 20.0]], 0.0, -90.0)
    res = run_scenario(sc, tmp_path, quick(tmp_path / "run"))
    assert res.reached_goal and res.summary["contacts"] == []
    log = np.genfromtxt(tmp_path / "run" / "log.csv", delimiter=",", names=True, usecols=(2, 3))
    east = (log["y_m"] > 95.0) & (log["x_m"] < 90.0)
    y_at = lambda x: float(np.interp(x, log["x_m"][east], log["y_m"][east]))  # noqa: E731
    assert y_at(20.0) == pytest.approx(104.8, abs=0.2)   # starts in the outer lane
    assert y_at(85.0) == pytest.approx(101.6, abs=0.2)   # in the inner lane before the right turn
    south = (log["x_m"] > 100.0) & (log["y_m"] < 80.0)
    assert np.all(log["x_m"][south] > 100.5)              # southbound on the east side: the left of its way


def test_a_drawn_map_imported_left_hand_is_driven_on_the_left_by_sumo_and_the_car(tmp_path):
    """A drawn plus (7 m roads) imported with --lefthand: east on the left of the axis (y = 101.75), the
    far-side turn (right, across the oncoming lane) at the centre, south on the east side (x = 101.75)."""
    from cosim.world.drawing_import import import_drawing
    from sumo_helpers import write_rect_drawing

    src = write_rect_drawing(tmp_path / "plus", 200.0, {"ew": (0.0, 96.5, 200.0, 103.5),
                                                        "ns": (96.5, 0.0, 103.5, 200.0)})
    m = import_drawing(src, "plus_left", out_root=tmp_path / "out", lefthand=True)
    assert m.traffic_side.lefthand and m.lanes_on_road > 0.9
    sc = scenario(m.map_dir, [[20.0, 101.75], [101.75, 20.0]], 0.0, -90.0,
                  traffic={"vehicles_per_hour": 900.0}, simulation={"seed": 3})
    others: list[tuple[float, float, float, float]] = []
    res = run_scenario(sc, tmp_path, quick(tmp_path / "run", tick_observer=traffic_poses(others)))
    s = res.summary
    assert res.reached_goal and s["collisions"] == 0 and s["contacts"] == [], s["contacts"]
    # the turn through the drawn junction's corner costs most of it (0.34 m rms in its right-hand mirror too)
    assert s["lane_offset_rms_m"] < 0.45
    log = np.genfromtxt(tmp_path / "run" / "log.csv", delimiter=",", names=True, usecols=(2, 3, 4, 6))
    side = side_offsets_m(m.net_file, np.column_stack([log["x_m"], log["y_m"]]), log["theta_rad"], log["v_mps"])
    assert len(side) > 100 and np.all(side > 1.0) and np.all(side < 2.5)  # the car: left of the axis, in lane
    assert abs(float(np.median(side)) - 1.75) < 0.1
    o = np.asarray(others[::5], float)
    traffic_side = side_offsets_m(m.net_file, o[:, :2], o[:, 2], o[:, 3])
    assert len(traffic_side) > 50, len(traffic_side)
    assert np.median(traffic_side) == pytest.approx(1.75, abs=0.15) and np.mean(traffic_side > 1.0) > 0.95
    shutil.rmtree(tmp_path / "run")
