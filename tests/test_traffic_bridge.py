"""The SUMO bridge on real SUMO (libsumo): lights, persons, other vehicles, the ego car, determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.errors import MissingPartError
from cosim.scenario import scenario_from_dict
from cosim.traffic import SumoBridge, SumoError
from cosim.traffic.snapshot import LIGHT_COLOUR
from cosim.traffic.sumo_frames import footprints_from_front, heading_to_sumo_angle, sumo_angle_to_heading
from cosim.world.codes import Code
from cosim.world.dynamic import paint_dynamic_layer
from cosim.world.grid import OccupancyGrid
from cosim.world.osm import import_osm
from cosim.world.state import VehicleState
from cosim.world.net_lanes import read_net

from sumo_helpers import write_crossroads_osm, write_straight_osm


@pytest.fixture(scope="module")
def crossroads(tmp_path_factory):
    root = tmp_path_factory.mktemp("bridge_crossroads")
    r = import_osm(write_crossroads_osm(root), "crossroads", resolution_m=0.25, out_root=root / "out")
    return r.net_file, OccupancyGrid.load(r.map_dir)


@pytest.fixture(scope="module")
def straight(tmp_path_factory):
    root = tmp_path_factory.mktemp("bridge_straight")
    r = import_osm(write_straight_osm(root), "straight", resolution_m=0.25, out_root=root / "out")
    net = read_net(r.net_file)
    east = sorted((e for e in net.getEdges() if e.getToNode().getCoord()[0] > e.getFromNode().getCoord()[0] + 1),
                  key=lambda e: e.getFromNode().getCoord()[0])
    car_lane = [l for l in east[0].getLanes() if l.allows("passenger")][0]
    lane_y = float(np.mean([p[1] for p in car_lane.getShape()]))
    return r.net_file, OccupancyGrid.load(r.map_dir), [e.getID() for e in east], lane_y


def _scenario(**sections):
    return scenario_from_dict(sections)


def test_angle_conventions():
    assert sumo_angle_to_heading(0.0) == pytest.approx(math.pi / 2)   # north
    assert sumo_angle_to_heading(90.0) == pytest.approx(0.0)          # east
    assert sumo_angle_to_heading(180.0) == pytest.approx(-math.pi / 2)
    assert abs(sumo_angle_to_heading(270.0)) == pytest.approx(math.pi)
    for th in (-3.0, -1.0, 0.0, 0.5, 2.0, math.pi):
        assert sumo_angle_to_heading(heading_to_sumo_angle(th)) == pytest.approx(th if th != -math.pi else math.pi)
    fp = footprints_from_front(np.array([[10.0, 0.0]]), np.array([0.0]), np.array([4.0]), np.array([2.0]))
    assert fp[0] == pytest.approx(np.array([[10, 1], [10, -1], [6, -1], [6, 1]]))


def test_car_behind_the_stopped_ego_brakes_and_does_not_pass(straight):
    net_file, grid, east, y = straight
    sc = _scenario()
    ego = VehicleState(x=200.0, y=y, theta=0.0, v=0.0)
    with SumoBridge(net_file, grid, sc) as b:
        b.start(np.array([[0.0, y], [400.0, y]]), ego)
        assert b.ego_route[:1] == [east[0]]
        b.add_vehicle("follower", east, depart_pos_m=5.0, depart_speed="max")
        ego_rear_x = ego.x - sc.vehicle.rear_overhang_m
        speeds, fronts = [], []
        for _ in range(400):
            snap = b.step()
            b.move_ego(ego)
            assert "ego" not in snap.vehicle_ids
            if "follower" in snap.vehicle_ids:
                i = snap.vehicle_ids.index("follower")
                fronts.append(snap.vehicle_footprints[i, :2, 0].max())
                speeds.append(snap.vehicle_speed[i])
        assert max(speeds) > 8.0                          # it was driving ...
        assert speeds[-1] < 0.05                          # ... and stopped behind the ego
        assert max(fronts) < ego_rear_x                   # never into or through it
        assert ego_rear_x - fronts[-1] < 5.0              # queued right behind, not far away
        ex, ey, eth = b.ego_pose()
        assert (ex, ey, eth) == pytest.approx((ego.x, ego.y, 0.0), abs=1e-6)


def test_ego_follows_the_fmu_pose_with_its_speed_and_survives_leaving_the_net(straight):
    net_file, grid, east, y = straight
    with SumoBridge(net_file, grid, _scenario()) as b:
        state = VehicleState(x=20.0, y=y, theta=0.0, v=5.0)
        b.start(np.array([[0.0, y], [400.0, y]]), state)
        for k in range(30):
            b.step()
            state = VehicleState(x=20.0 + 0.5 * (k + 1), y=y, theta=0.0, v=5.0)
            b.move_ego(state)
        b.step()
        assert b.api.vehicle.getSpeed("ego") == pytest.approx(5.0, abs=1e-3)
        assert b.ego_pose()[0] == pytest.approx(state.x, abs=1e-6)
        # off the network (60 m north of the road, heading north), then back on it
        for k in range(20):
            off = VehicleState(x=100.0, y=y + 60.0 + 0.3 * k, theta=math.pi / 2, v=3.0)
            b.move_ego(off)
            b.step()
            assert "ego" in b.api.vehicle.getIDList()
            assert b.api.vehicle.getLaneID("ego") == ""   # off-road: no phantom on the nearest lane
            assert b.ego_pose() == pytest.approx((off.x, off.y, off.theta), abs=1e-6)
        back = VehicleState(x=120.0, y=y, theta=0.0, v=2.0)
        b.move_ego(back)
        b.step()
        assert b.ego_pose() == pytest.approx((back.x, back.y, 0.0), abs=1e-6)
        assert b.api.vehicle.getLaneID("ego").startswith(east[0])


def test_ego_route_follows_a_path_through_the_junction(crossroads):
    net_file, grid = crossroads
    net = read_net(net_file)
    # west -> junction 1 -> north: along the eastbound lane, then the northbound one
    west_in = [l for l in net.getEdge("100#1").getLanes() if l.allows("passenger")][0].getShape()
    north_out = [l for l in net.getEdge("102#1").getLanes() if l.allows("passenger")][0].getShape()
    path = np.array([west_in[0], west_in[-1], north_out[0], north_out[-1]])
    with SumoBridge(net_file, grid, _scenario()) as b:
        b.start(path, VehicleState(x=path[0][0] + 1, y=path[0][1], theta=0.0))
        assert b.ego_route == ["100#1", "102#1"]
        assert list(b.api.vehicle.getRoute("ego")) == ["100#1", "102#1"]


def _expected_colour(program, link_index: int, t_s: float) -> str:
    phases = program.getPhases()
    cycle = sum(p.duration for p in phases)
    t = math.fmod(t_s, cycle)
    for p in phases:
        if t < p.duration - 1e-9:
            return LIGHT_COLOUR[p.state[link_index]]
        t -= p.duration
    return LIGHT_COLOUR[phases[-1].state[link_index]]


def test_light_zones_follow_their_sumo_program_over_a_cycle(crossroads):
    net_file, grid = crossroads
    program = read_net(net_file).getTLS("1").getPrograms()["0"]
    cycle_s = sum(p.duration for p in program.getPhases())
    zones = [z for z in grid.zones if z.code == Code.TRAFFIC_LIGHT]
    assert len(zones) == 4
    seen = {z.index: set() for z in zones}
    mismatches = 0
    with SumoBridge(net_file, grid, _scenario()) as b:
        b.start(np.zeros((0, 2)), VehicleState(x=-100.0, y=-100.0, theta=0.0))
        for _ in range(int(round(cycle_s / 0.1)) + 10):
            snap = b.step()
            assert set(snap.light_states) == set(seen)
            for z in zones:
                colour = snap.light_states[z.index]
                seen[z.index].add(colour)
                # SUMO's state at time t is the phase running during the step that ended at t
                mismatches += colour != _expected_colour(program, z.link_index, snap.time_s - 0.1)
    assert mismatches == 0
    for colours in seen.values():
        assert colours == {"r", "y", "g"}


def test_a_person_on_a_crossing_is_in_the_snapshot_and_a_code5_cell(crossroads):
    net_file, grid = crossroads
    sc = _scenario(traffic={"persons_per_hour": 3600.0})
    found = None
    with SumoBridge(net_file, grid, sc) as b:
        b.start(np.zeros((0, 2)), VehicleState(x=-100.0, y=-100.0, theta=0.0))
        for _ in range(1200):
            snap = b.step()
            if len(snap.person_ids):
                codes = grid.lookup(snap.persons_xy)
                on = np.nonzero(codes == Code.CROSSWALK)[0]
                if len(on):
                    found = snap, int(on[0])
                    break
    assert found is not None, "no person reached a crossing in 120 s"
    snap, i = found
    assert snap.person_ids[i].startswith("ped")
    layer = paint_dynamic_layer(grid, snap)
    assert grid.lookup(snap.persons_xy[i], layer=layer) == Code.PERSON
    assert grid.lookup(snap.persons_xy[i]) == Code.CROSSWALK  # the static grid is untouched


def test_scripted_pedestrians_move_as_specified_and_sumo_traffic_brakes_for_them(straight):
    net_file, grid, east, y = straight
    walker = {"start": [250.0, y - 4.0], "heading_deg": 90.0, "start_time_s": 2.0, "duration_s": 8.0,
              "distance_m": 4.0}
    sc = _scenario(events={"pedestrians": [walker]})
    with SumoBridge(net_file, grid, sc) as b:
        b.start(np.zeros((0, 2)), VehicleState(x=100.0, y=y - 50.0, theta=0.0))
        b.add_vehicle("car", east, depart_pos_m=150.0, depart_speed="max")
        car_front = []
        for _ in range(150):
            snap = b.step()
            t = snap.time_s
            present = "scripted_0" in snap.person_ids
            assert present == (2.0 - 1e-9 <= t <= 10.0 + 1e-9), t
            if present:
                i = snap.person_ids.index("scripted_0")
                expect = (250.0, y - 4.0 + 0.5 * (t - 2.0))
                assert snap.persons_xy[i] == pytest.approx(expect, abs=1e-9)
                assert snap.persons_heading[i] == pytest.approx(math.pi / 2)
                assert snap.persons_speed[i] == pytest.approx(0.5)
                assert b.api.person.getPosition("scripted_0") == pytest.approx(expect, abs=1e-6)
            if "car" in snap.vehicle_ids:
                k = snap.vehicle_ids.index("car")
                car_front.append((t, snap.vehicle_footprints[k, :2, 0].max(), snap.vehicle_speed[k]))
        assert "scripted_0" not in b.api.person.getIDList()
    # the walker is on the car lane from t = 2 + 8*(~3.4/4) s; the car, 100 m behind at 13 m/s, stops short of it
    before = [x for t, x, v in car_front if t <= 10.0]
    assert max(before) < 250.0
    stopped = [v for t, x, v in car_front if 8.0 <= t <= 10.0]
    assert stopped and min(stopped) < 0.5
    assert car_front[-1][1] > 250.0   # and drives on once the walker is gone


def _run(net_file, grid, seed: int, ticks: int = 250):
    sc = _scenario(simulation={"seed": seed}, traffic={"vehicles_per_hour": 3000.0, "persons_per_hour": 2000.0})
    out = []
    with SumoBridge(net_file, grid, sc) as b:
        b.start(np.zeros((0, 2)), VehicleState(x=-100.0, y=-100.0, theta=0.0))
        for _ in range(ticks):
            s = b.step()
            out.append((s.vehicle_ids, s.vehicle_footprints.copy(), s.vehicle_speed.copy(), s.person_ids,
                        s.persons_xy.copy(), dict(s.light_states)))
    return out


def test_same_seed_same_snapshots_other_seed_other_traffic(crossroads):
    net_file, grid = crossroads
    a, b, c = _run(net_file, grid, 7), _run(net_file, grid, 7), _run(net_file, grid, 8)
    assert sum(len(x[0]) for x in a) > 200 and sum(len(x[3]) for x in a) > 50
    for sa, sb in zip(a, b):
        assert sa[0] == sb[0] and sa[3] == sb[3] and sa[5] == sb[5]
        assert np.array_equal(sa[1], sb[1]) and np.array_equal(sa[2], sb[2]) and np.array_equal(sa[4], sb[4])
    assert any(sa[0] != sc_[0] or not np.array_equal(sa[1], sc_[1]) for sa, sc_ in zip(a, c))


def test_subscriptions_and_getters_give_the_same_snapshot(crossroads):
    net_file, grid = crossroads
    sc = _scenario(traffic={"vehicles_per_hour": 3000.0, "persons_per_hour": 2000.0})
    snaps = {}
    for subs in (True, False):
        with SumoBridge(net_file, grid, sc, use_subscriptions=subs) as b:
            b.start(np.zeros((0, 2)), VehicleState(x=-100.0, y=-100.0, theta=0.0))
            snaps[subs] = [b.step() for _ in range(200)][-1]
    s, g = snaps[True], snaps[False]
    assert len(s.vehicle_ids) > 3
    assert sorted(s.vehicle_ids) == sorted(g.vehicle_ids) and sorted(s.person_ids) == sorted(g.person_ids)
    order = [g.vehicle_ids.index(v) for v in s.vehicle_ids]
    assert np.allclose(s.vehicle_footprints, g.vehicle_footprints[order])
    assert s.light_states == g.light_states


def test_one_sumo_per_process_and_idempotent_close(crossroads, tmp_path):
    net_file, grid = crossroads
    first = SumoBridge(net_file, grid, _scenario(), out_dir=tmp_path / "sumo_out")
    first.start(np.zeros((0, 2)), VehicleState(x=0.0, y=0.0, theta=0.0))
    try:
        second = SumoBridge(net_file, grid, _scenario())
        with pytest.raises(SumoError, match="another SumoBridge is running"):
            second.start(np.zeros((0, 2)), VehicleState(x=0.0, y=0.0, theta=0.0))
        first.step()
    finally:
        first.close()
    first.close()
    with pytest.raises(SumoError, match="not running"):
        first.step()
    assert (tmp_path / "sumo_out" / "sumo_tripinfo.xml").is_file()
    # a new bridge can start once the first is closed
    with SumoBridge(net_file, grid, _scenario()) as again:
        again.start(np.zeros((0, 2)), VehicleState(x=0.0, y=0.0, theta=0.0))
        assert again.step().time_s == pytest.approx(0.1)


def test_gui_without_a_display_is_a_clear_error(crossroads, monkeypatch):
    net_file, grid = crossroads
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    b = SumoBridge(net_file, grid, _scenario(), gui=True)
    with pytest.raises(MissingPartError, match="display"):
        b.start(np.zeros((0, 2)), VehicleState(x=0.0, y=0.0, theta=0.0))
    assert SumoBridge._active is None


def test_gui_with_a_display_nobody_serves_fails_at_once(crossroads, monkeypatch):
    """A stale DISPLAY (no X server there) is named before SUMO starts, not after TraCI's minute of retries."""
    import time
    from pathlib import Path

    n = next(i for i in range(250, 400) if not Path(f"/tmp/.X11-unix/X{i}").exists())
    net_file, grid = crossroads
    monkeypatch.setenv("DISPLAY", f":{n}")
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    t0 = time.monotonic()
    with pytest.raises(MissingPartError, match=f"DISPLAY=:{n} does not answer"):
        SumoBridge(net_file, grid, _scenario(), gui=True).start(np.zeros((0, 2)), VehicleState(x=0.0, y=0.0, theta=0.0))
    assert time.monotonic() - t0 < 15.0  # not the minute of retries
    assert SumoBridge._active is None


def test_a_light_zone_naming_an_unknown_light_is_an_error(crossroads):
    net_file, grid = crossroads
    from dataclasses import replace
    bad = replace(grid, zones=[replace(z, tls_id="nope") if z.code == Code.TRAFFIC_LIGHT else z for z in grid.zones])
    with pytest.raises(SumoError, match="re-import the map"):
        SumoBridge(net_file, bad, _scenario()).start(np.zeros((0, 2)), VehicleState(x=0.0, y=0.0, theta=0.0))
    assert SumoBridge._active is None


def test_a_grid_of_another_map_is_refused(crossroads, straight):
    net_file, _ = crossroads
    _, other_grid, _, _ = straight
    with pytest.raises(SumoError, match="do not match"):
        SumoBridge(net_file, other_grid, _scenario()).start(np.zeros((0, 2)), VehicleState(x=0.0, y=0.0, theta=0.0))
    assert SumoBridge._active is None


def test_warm_up_runs_traffic_before_the_ego_and_run_time_starts_at_zero(crossroads):
    net_file, grid = crossroads
    sc = _scenario(traffic={"vehicles_per_hour": 3600.0, "warmup_s": 30.0})
    with SumoBridge(net_file, grid, sc) as b:
        b.start(np.zeros((0, 2)), VehicleState(x=-100.0, y=-100.0, theta=0.0))
        snap = b.step()
        assert snap.time_s == pytest.approx(0.1)
        assert b.api.simulation.getTime() == pytest.approx(30.1)
        assert len(snap.vehicle_ids) >= 3          # traffic is already on the roads


def test_route_file_demand_is_loaded_relative_to_the_scenario(crossroads, tmp_path):
    net_file, grid = crossroads
    (tmp_path / "demand.rou.xml").write_text(
        '<routes><vType id="bus_like" length="10" vClass="passenger"/>'
        '<vehicle id="scheduled" type="bus_like" depart="0.5" departSpeed="max">'
        '<route edges="100#0 100#1 100#2"/></vehicle></routes>')
    sc = scenario_from_dict({"traffic": {"route_file": "demand.rou.xml"}})
    from dataclasses import replace
    with SumoBridge(net_file, grid, sc, scenario_dir=tmp_path) as b:
        b.start(np.zeros((0, 2)), VehicleState(x=-100.0, y=-100.0, theta=0.0))
        snaps = [b.step() for _ in range(20)]
    assert "scheduled" in snaps[-1].vehicle_ids
    fp = snaps[-1].vehicle_footprints[snaps[-1].vehicle_ids.index("scheduled")]
    assert np.linalg.norm(fp[0] - fp[3]) == pytest.approx(10.0, abs=1e-6)  # its own length
    with pytest.raises(SumoError, match="route_file"):
        SumoBridge(net_file, grid, replace(sc, traffic=replace(sc.traffic, route_file="missing.rou.xml")),
                   scenario_dir=tmp_path).start(
            np.zeros((0, 2)), VehicleState(x=0.0, y=0.0, theta=0.0))
    assert SumoBridge._active is None


def test_an_orphaned_libsumo_is_closed_by_the_next_bridge(crossroads):
    import libsumo

    from cosim.world.sumo_tools import sumo_binary

    net_file, grid = crossroads
    libsumo.start([str(sumo_binary("sumo")), "-n", str(net_file), "--no-step-log", "true"])  # never closed
    with SumoBridge(net_file, grid, _scenario()) as b:
        b.start(np.zeros((0, 2)), VehicleState(x=0.0, y=0.0, theta=0.0))
        assert b.step().time_s == pytest.approx(0.1)
    assert not libsumo.simulation.isLoaded()


def test_gui_uses_sumo_gui_over_traci_when_a_display_exists(crossroads, monkeypatch):
    net_file, grid = crossroads
    monkeypatch.setenv("DISPLAY", ":99")
    monkeypatch.setattr("cosim.traffic.display.x_display_answers", lambda display: True)
    b = SumoBridge(net_file, grid, _scenario(), gui=True)
    cmd = b._sumo_command()
    assert cmd[0].endswith("sumo-gui") and "--start" in cmd and "--quit-on-end" in cmd
    import traci
    assert b._open_api() is traci


def _stop_sign_merge(net_file, grid, ego_on_road: bool):
    """A SUMO car stops at the crossroads' stop sign (way 101 into node 6) and turns left onto the
    service road, north, while the ego drives north on that road through node 6 at 3 m/s."""
    sc = _scenario()
    y0, v = 110.0, 3.0
    path = np.array([[452.0, 60.0], [452.0, 142.0], [452.1, 157.0], [452.2, 280.0]])
    far = VehicleState(x=600.0, y=600.0, theta=0.0)
    t_enter, t_ego_through, min_gap = None, None, np.inf
    with SumoBridge(net_file, grid, sc) as b:
        b.start(path, VehicleState(x=452.0, y=y0, theta=math.pi / 2, v=v) if ego_on_road else far)
        b.add_vehicle("car", ["101", "103#1"], depart_pos_m=100.0, depart_speed="max")
        for k in range(300):
            snap = b.step()
            ego = VehicleState(x=452.0, y=y0 + v * 0.1 * (k + 1), theta=math.pi / 2, v=v) if ego_on_road else far
            b.move_ego(ego)
            front_y = ego.y + sc.vehicle.front_offset_m
            if t_ego_through is None and ego_on_road and front_y > 149.5:
                t_ego_through = snap.time_s
            if "car" in snap.vehicle_ids:
                if t_enter is None and b.api.vehicle.getRoadID("car").startswith(":6"):
                    t_enter = snap.time_s
                fp = snap.vehicle_footprints[snap.vehicle_ids.index("car")]
                if ego_on_road:
                    min_gap = min(min_gap, float(np.min(np.hypot(fp[:, 0] - ego.x, fp[:, 1] - front_y))))
        assert not b.api.simulation.getCollisions()
    return t_enter, t_ego_through, min_gap


def test_a_car_at_a_stop_sign_yields_to_the_ego_on_the_major_road(crossroads):
    net_file, grid = crossroads
    t_alone, _, _ = _stop_sign_merge(net_file, grid, ego_on_road=False)
    t_enter, t_ego_through, min_gap = _stop_sign_merge(net_file, grid, ego_on_road=True)
    assert t_alone is not None and t_enter is not None and t_ego_through is not None
    assert t_enter > t_alone + 3.0          # it waited for the ego ...
    assert t_enter >= t_ego_through - 0.5   # ... until the ego's front was through the junction
    assert min_gap > 2.0
