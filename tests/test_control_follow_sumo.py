"""Car following in the full loop: a SUMO car standing on the ego's route ahead, then driving off."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from cosim.master import RunOptions, run_scenario
from cosim.report.runlog import read_log
from cosim.scenario import load_scenario, scenario_folder
from cosim.traffic.sumo_types import EGO_ID

LEADER = "leader"
AHEAD_M = 30.0          # the leader's front this far ahead of the ego's front on the ego's lane
RELEASE_TICK = 200      # the leader stands until then (20 s), then drives off


def lane_position(shape: np.ndarray, xy) -> float:
    """Arc length along a lane's polyline of the point nearest ``xy``."""
    a, b = shape[:-1], shape[1:]
    seg = b - a
    length = np.hypot(seg[:, 0], seg[:, 1])
    t = np.clip(((np.asarray(xy) - a) * seg).sum(axis=1) / np.maximum(length ** 2, 1e-12), 0.0, 1.0)
    foot = a + t[:, None] * seg
    i = int(np.argmin(np.hypot(*(foot - xy).T)))
    return float(np.concatenate([[0.0], np.cumsum(length)])[i] + t[i] * length[i])


def test_the_car_stops_behind_a_standing_sumo_car_and_follows_it_off(tmp_path):
    sc = load_scenario("track_basic")
    gap_m = sc.controller.follow_standstill_gap_m

    def observe(master, tick, phase):
        if phase != "traffic":
            return
        api = master.bridge.api
        if tick == 1:
            # the leader's front on the ego's route, about AHEAD_M beyond the point beside the ego's front
            edges = master.bridge.ego_route
            st, front_m = master.state, master.bridge.ego_front_offset_m
            front_xy = (st.x + front_m * math.cos(st.theta), st.y + front_m * math.sin(st.theta))
            pos = lane_position(np.asarray(api.lane.getShape(f"{edges[0]}_0")), front_xy) + AHEAD_M
            i = 0
            # on a later edge of the route (junctions' internal lanes are not counted: a little nearer)
            while pos > api.lane.getLength(f"{edges[i]}_0") - 1.0:
                pos -= api.lane.getLength(f"{edges[i]}_0")
                i += 1
            master.bridge.add_vehicle(LEADER, edges[i:], depart_pos_m=max(pos, 5.0))
        elif tick == 2:
            api.vehicle.setSpeed(LEADER, 0.0)
        elif tick == RELEASE_TICK:
            api.vehicle.setSpeed(LEADER, -1.0)     # back to SUMO's own car following

    res = run_scenario(sc, scenario_folder("track_basic"),
                       RunOptions(transport="inprocess", out=tmp_path / "run", progress=False, plots=False,
                                  animation=False, max_ticks=300, tick_observer=observe))
    log = read_log(tmp_path / "run" / "log.csv")
    ahead = log["vehicle_ahead"].astype(bool)
    d = log["vehicle_ahead_distance_m"]
    v = log["v_mps"]
    tick = log["tick"]
    assert ahead[5:RELEASE_TICK].all()                     # seen all the time it stands in front
    standing = (tick > 120) & (tick < RELEASE_TICK)
    assert v[standing].max() < 0.05                        # the car stopped behind it ...
    assert (log["reason"][standing] == "vehicle_ahead").all()
    assert d[ahead].min() >= gap_m - 0.3                   # ... the standstill gap behind (within a cell or two)
    assert d[standing].max() <= gap_m + 1.0
    assert int(log["collisions"][-1]) == 0 and not log["proximity_collision"].any()
    assert v[tick > RELEASE_TICK + 50].max() > 2.0         # and drove on when it left
    assert res.summary["ticks"] == 300
    assert np.isfinite(d[ahead]).all()


def test_heavy_traffic_a_car_passing_alongside_does_not_release_the_car_into_a_standing_one(tmp_path):
    """The default scenario with 3000 vehicles/h and 2000 persons/h (issue 13, item 8).

    At 50 s the car stood 0.88 m behind a standing car while another passed alongside at 8 m/s; only the
    nearest (the passing one, distance 0) was followed, so the car started and drove into the standing one.
    """
    src = load_scenario("campus_lights_stops")
    # on the grid planner's path, where the case was found (the lane path meets the traffic differently);
    # the vehicle-ahead check is the same in every planner mode
    sc = dataclasses.replace(src, traffic=dataclasses.replace(src.traffic, vehicles_per_hour=3000.0,
                                                              persons_per_hour=2000.0),
                             planner=dataclasses.replace(src.planner, mode="grid"))
    gap_m = sc.controller.follow_standstill_gap_m
    seen: list[tuple[int, float, float, tuple]] = []

    def observe(master, tick, phase):
        if phase == "end":
            rec = master.last_tick
            seen.append((tick, rec.command.v_cmd, master.state.v, rec.readings.flags.vehicles_ahead))

    run_scenario(sc, scenario_folder("campus_lights_stops"),
                 RunOptions(transport="inprocess", out=tmp_path / "run", progress=False, plots=False,
                            animation=False, max_ticks=520, tick_observer=observe))
    near = 0
    for (_, v_prev, _, _), (tick, v_cmd, _, ahead) in zip(seen, seen[1:]):
        standing = [d for d, v_lead in ahead if abs(v_lead) < 0.1]
        near += any(d < gap_m + 0.5 for d in standing)
        if any(d < gap_m for d in standing):
            assert v_cmd <= v_prev, f"tick {tick}: sped up to {v_cmd} m/s with a standing car {ahead}"
    assert near >= 100                            # it stood behind a car (with others passing) for 10 s and more
    # from tick 440 on the car crept no faster than 0.2 m/s (before: 1.3 m/s, into the standing car at tick 500)
    assert max(v for tick, _, v, _ in seen if 440 <= tick <= 505) <= 0.2 + 1e-9
