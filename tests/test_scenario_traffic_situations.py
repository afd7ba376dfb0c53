"""The traffic-situation scenarios (scenarios/junction_*.toml on maps/junctions), run in full with real SUMO.

Each asserts its outcome: who waited for whom (the ego's speed-law reason, SUMO's vehicles' speeds), no
contact, the goal reached, tracking within 0.05 m RMS, and SUMO's collision output empty of the ego.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cosim.master import RunOptions, run_scenario
from cosim.report.runlog import read_log
from cosim.scenario import load_scenario, scenario_folder

#: the ego stands when slower than this (m/s)
STANDING_MPS = 0.05


class Watch:
    """Per tick: SUMO's speed and lane of the named vehicles and persons, and the ego's link facts."""

    def __init__(self, *ids: str):
        self.ids = ids
        self.speed: dict[str, list[float]] = {i: [] for i in ids}
        self.ego_x: list[float] = []
        self.links: list = []

    def __call__(self, master, tick, phase):
        if phase != "traffic":
            return
        api = master.bridge.api
        vehicles, persons = set(api.vehicle.getIDList()), set(api.person.getIDList())
        for i in self.ids:
            getter = api.vehicle.getSpeed if i in vehicles else api.person.getSpeed if i in persons else None
            self.speed[i].append(getter(i) if getter else np.nan)
        self.ego_x.append(master.state.x)
        self.links.append(master.snapshot.ego_link)


def run(name: str, tmp_path: Path, watch: Watch | None = None):
    res = run_scenario(load_scenario(name), scenario_folder(name),
                       RunOptions(transport="inprocess", out=tmp_path / name, progress=False, plots=False,
                                  animation=False, tick_observer=watch))
    s = res.summary
    assert s["end_reason"] == "goal" and s["reached_goal"]
    assert s["contacts"] == [] and s["collisions"] == 0
    assert s["sumo_ego_collisions"]["count"] == 0
    assert s["cross_track_error_rms_m"] <= 0.05
    return s, read_log(tmp_path / name / "log.csv")


def standing_s(log, reason: str) -> float:
    """Seconds the ego stood still with ``reason`` binding."""
    return float(np.sum((log["v_mps"] < STANDING_MPS) & (log["reason"] == reason))) * 0.1


def test_a_car_on_the_minor_road_waits_for_the_ego_on_the_major_road(tmp_path):
    w = Watch("minor")
    _, log = run("junction_major_priority", tmp_path, w)
    assert "yield" not in set(log["reason"])                  # the ego never yields
    v = np.asarray(w.speed["minor"])
    before = np.asarray(w.ego_x) < 200.0                      # until the ego is through the junction
    assert np.nanmin(v[before]) < 0.1                         # the minor car stood at its line
    assert {f.state for f in w.links if f is not None} == {"M"}


def test_the_ego_on_the_minor_road_yields_to_a_stream(tmp_path):
    _, log = run("junction_minor_yields", tmp_path)
    waited = standing_s(log, "yield")
    assert 10.0 < waited < 60.0
    stood = (log["v_mps"] < STANDING_MPS) & (log["reason"] == "yield")
    assert np.all(log["y_m"][stood] < 142.0)                  # before the major road's lanes, not on them


def test_the_ego_turning_left_waits_for_oncoming_traffic(tmp_path):
    w = Watch()
    _, log = run("junction_oncoming_turn", tmp_path, w)
    assert 5.0 < standing_s(log, "yield") < 60.0
    assert any(f is not None and f.state == "m" and f.foes for f in w.links)


def test_the_ego_stops_behind_a_leader_braking_hard(tmp_path):
    w = Watch("leader")
    _, log = run("junction_leader_brakes", tmp_path, w)
    v_leader = np.asarray(w.speed["leader"])
    assert np.nanmin(np.diff(v_leader)) < -0.5               # the leader braked at more than 5 m/s2
    assert standing_s(log, "vehicle_ahead") > 3.0
    d = log["vehicle_ahead_distance_m"][log["vehicle_ahead"].astype(bool)]
    assert d.min() > 1.5


def test_the_ego_waits_behind_a_car_standing_in_its_lane(tmp_path):
    _, log = run("junction_standing_car", tmp_path)
    assert 10.0 < standing_s(log, "vehicle_ahead") < 50.0


def test_the_ego_yields_to_a_person_on_the_zebra_crossing(tmp_path):
    w = Watch("walker")
    _, log = run("junction_zebra_person", tmp_path, w)
    held = (log["reason"] == "crossing_person") | (log["reason"] == "person")
    assert standing_s(log, "crossing_person") + standing_s(log, "person") > 1.0
    assert np.all(log["x_m"][held & (log["v_mps"] < STANDING_MPS)] < 100.0 - 2.0)   # before the crossing


def test_the_ego_yields_entering_the_roundabout_and_leaves_by_the_east_arm(tmp_path):
    w = Watch()
    s, log = run("junction_roundabout", tmp_path, w)
    assert any(f is not None and f.state == "m" and f.foes for f in w.links)
    assert float(np.sum(log["reason"] == "yield")) * 0.1 > 1.0     # held at the ring's edge for the cars in it
    assert log["x_m"][-1] > 290.0


def test_behind_a_car_that_never_moves_the_run_logs_blocked_and_ends_blocked(tmp_path):
    """junction_standing_car with the car standing for good: one lane each way, no lane to pass by."""
    import tomllib

    import tomli_w

    from cosim import paths

    routes = (paths.SCENARIOS_DIR / "routes" / "junctions_standing.rou.xml").read_text()
    (tmp_path / "forever.rou.xml").write_text(routes.replace('duration="45"', 'duration="10000"'))
    data = tomllib.loads((paths.SCENARIOS_DIR / "junction_standing_car.toml").read_text())
    data["map"] = str(paths.MAPS_DIR / "junctions")
    data["traffic"]["route_file"] = str(tmp_path / "forever.rou.xml")
    data["simulation"]["end_time_s"] = 400.0
    (tmp_path / "blocked.toml").write_text(tomli_w.dumps(data))
    res = run_scenario(load_scenario(tmp_path / "blocked.toml"), tmp_path,
                       RunOptions(transport="inprocess", out=tmp_path / "run", progress=False, plots=False,
                                  animation=False))
    s = res.summary
    assert s["end_reason"] == "blocked" and not s["reached_goal"] and s["contacts"] == []
    events = [e for e in s["events"] if e["event"].startswith("blocked")]
    assert [e["event"] for e in events] == ["blocked", "blocked_end"]
    assert {e["leader"] for e in events} == {"standing"}
    assert events[1]["time_s"] - events[0]["time_s"] == pytest.approx(100.0, abs=0.2)
    assert any("blocked" in w and "standing" in w for w in s["warnings"])
