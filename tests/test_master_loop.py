"""The closed loop: determinism across transports, dead nodes, hand-started nodes, the ego in SUMO, goals."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pytest
import tomli_w

from cosim import paths
from cosim.bus.zenoh_session import free_loopback_endpoint
from cosim.errors import MissingPartError, NodeError
from cosim.master import RunOptions, run_scenario
from cosim.report.runlog import read_log
from cosim.scenario import load_scenario, scenario_folder

ROOT = Path(__file__).resolve().parent.parent


def scenario_copy(tmp_path: Path, name: str, **changes) -> Path:
    """A shipped scenario written to tmp_path with its map as an absolute path and sections changed."""
    data = tomllib.loads((paths.SCENARIOS_DIR / f"{name}.toml").read_text())
    data["map"] = str(paths.MAPS_DIR / data.get("map", "campus"))
    for section, values in changes.items():
        if isinstance(values, dict):
            data.setdefault(section, {}).update(values)
        else:
            data[section] = values
    p = tmp_path / f"{name}.toml"
    p.write_text(tomli_w.dumps(data))
    return p


def quick(**kw) -> RunOptions:
    return RunOptions(progress=False, plots=False, animation=False, **kw)


@pytest.mark.slow
def test_inprocess_and_zenoh_logs_are_identical(tmp_path):
    from cosim.bus.zenoh_session import free_loopback_endpoint

    sc = load_scenario("track_basic")
    a = run_scenario(sc, paths.SCENARIOS_DIR, quick(transport="inprocess", out=tmp_path / "a", max_ticks=150))
    b = run_scenario(sc, paths.SCENARIOS_DIR, quick(transport="zenoh", out=tmp_path / "b", max_ticks=150,
                               endpoint=free_loopback_endpoint()))
    la, lb = (tmp_path / "a" / "log.csv").read_bytes(), (tmp_path / "b" / "log.csv").read_bytes()
    assert la == lb and la.count(b"\n") == 151
    assert a.summary["run_id"] == b.summary["run_id"]
    assert a.summary["transport"] == "inprocess" and b.summary["transport"] == "zenoh"
    assert b.summary["bus"]["foreign_dropped"] == 0 and b.summary["bus"]["stale_dropped"] == 0
    for name in ("sensors", "navigation", "control"):
        assert b.summary["node_step_time_s"][name]["n"] == 150
        assert b.summary["node_step_time_s"][name]["p99_s"] > 0


def test_same_seed_same_log_other_seed_other_log(tmp_path):
    sc = load_scenario("track_basic")
    run_scenario(sc, paths.SCENARIOS_DIR, quick(transport="inprocess", out=tmp_path / "a", max_ticks=80))
    run_scenario(sc, paths.SCENARIOS_DIR, quick(transport="inprocess", out=tmp_path / "b", max_ticks=80))
    assert (tmp_path / "a" / "log.csv").read_bytes() == (tmp_path / "b" / "log.csv").read_bytes()
    import dataclasses
    sc2 = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, seed=2))
    r = run_scenario(sc2, paths.SCENARIOS_DIR, quick(transport="inprocess", out=tmp_path / "c", max_ticks=80))
    assert (tmp_path / "c" / "log.csv").read_bytes() != (tmp_path / "a" / "log.csv").read_bytes()
    assert r.summary["seed"] == 2


def _descendants_of(pid: int) -> dict[int, str]:
    """Every process below ``pid`` (the nodes are forked by a launcher: grandchildren) and its command line."""
    parents, cmds = {}, {}
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
            parents[int(d.name)] = int(stat.rsplit(")", 1)[1].split()[1])
            cmds[int(d.name)] = (d / "cmdline").read_bytes().replace(b"\0", b" ").decode()
        except (OSError, ValueError, IndexError):
            continue
    out, frontier = {}, {pid}
    while frontier:
        frontier = {p for p, pp in parents.items() if pp in frontier and p not in out}
        out.update({p: cmds[p] for p in frontier})
    return out


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return False


@pytest.mark.slow
def test_killing_a_node_ends_the_run_naming_it(tmp_path):
    from cosim.bus.zenoh_session import free_loopback_endpoint

    scn = scenario_copy(tmp_path, "track_basic", transport={"endpoint": free_loopback_endpoint()})
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "cosim.cli", "run", str(scn), "--transport", "zenoh", "--out",
                             str(out), "--real-time", "--no-plots", "--no-animation", "--no-progress"],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        log = out / "log.csv"
        while time.monotonic() < deadline:  # the first flush (50 ticks) shows the loop is running
            if log.is_file() and log.read_text().count("\n") > 1:
                break
            assert proc.poll() is None, proc.communicate()
            time.sleep(0.1)
        below = _descendants_of(proc.pid)
        sensors = [p for p, cmd in below.items() if " node sensors " in cmd + " "]
        assert len(sensors) == 1, below
        t0 = time.monotonic()
        os.kill(sensors[0], signal.SIGKILL)
        _, err = proc.communicate(timeout=40)
        elapsed = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
    # noticed by the process watch: the message names the signal, which the 5 s node timeout could not; the bound
    # (well under the real-time run's remaining ~60 s) leaves a loaded machine time to close SUMO and the nodes
    assert elapsed < 30.0
    assert proc.returncode == NodeError.exit_code
    assert "node sensors" in err and "killed by signal 9" in err
    rows = read_log(out / "log.csv")
    assert len(rows["tick"]) >= 50 and list(rows["tick"][:3]) == [0.0, 1.0, 2.0]
    import json
    summary = json.loads((out / "summary.json").read_text())
    assert summary["end_reason"] == "error" and "sensors" in summary["error"]
    for pid, cmd in below.items():
        if _alive(pid):
            pytest.fail(f"process {pid} ({cmd}) survived the master")


@pytest.mark.slow
def test_a_node_started_by_hand_joins_the_run(tmp_path):
    ep = free_loopback_endpoint()
    scn = scenario_copy(tmp_path, "track_basic", transport={"endpoint": ep, "external_nodes": ["navigation", "control"]})

    def start(name: str, *extra: str) -> subprocess.Popen:
        # a node started by hand follows the secrets its masters name under tmp_path (run after run)
        return subprocess.Popen([sys.executable, "-m", "cosim.cli", "node", name, "--connect", ep,
                                 "--secret-file", str(tmp_path), *extra], cwd=ROOT,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)

    hand, once = start("navigation"), start("control", "--once")
    try:
        res = run_scenario(load_scenario(scn), scenario_folder(scn),
                           quick(transport="zenoh", out=tmp_path / "run", max_ticks=60))
        assert res.summary["ticks"] == 60
        assert "navigation" in res.summary["transport_detail"]["instances"]
        assert once.wait(10) == 0  # --once: one run, then exit
        assert hand.poll() is None  # by default a hand-started node keeps serving after the run
        once = start("control", "--once")
        res2 = run_scenario(load_scenario(scn), scenario_folder(scn),
                            quick(transport="zenoh", out=tmp_path / "run2", max_ticks=20))
        assert res2.summary["ticks"] == 20 and once.wait(10) == 0
        ref = run_scenario(load_scenario(scn), scenario_folder(scn),
                           quick(transport="inprocess", out=tmp_path / "ref", max_ticks=60))
        assert (tmp_path / "run" / "log.csv").read_bytes() == (tmp_path / "ref" / "log.csv").read_bytes()
        assert not list((tmp_path / "run" / "nodes").glob("node_navigation*"))  # not started by the master
    finally:
        for p in (hand, once):
            p.terminate()
        out, _ = hand.communicate(timeout=10)
    assert "until stopped" in out and "--once" in out  # the node says what it will do
    for r in (res, res2):  # a new secret for each run, read from the file its master named
        assert f"serving run {r.summary['bus_run_id']}" in out and f"run {r.summary['bus_run_id']} closed" in out
    assert "waiting for the next run" in out


def test_the_ego_in_sumo_follows_the_fmu_pose_every_tick(tmp_path):
    gaps = []

    def observe(master, tick, phase):
        # SUMO applies a move at its next step: after it stepped, the ego must be where the FMU left it
        if phase != "traffic":
            return
        x, y, th = master.bridge.ego_pose()
        st = master.state
        gaps.append((math.hypot(x - st.x, y - st.y), abs(math.remainder(th - st.theta, 2 * math.pi))))

    sc = load_scenario("track_basic")
    run_scenario(sc, paths.SCENARIOS_DIR,
                 quick(transport="inprocess", out=tmp_path / "run", max_ticks=300, tick_observer=observe))
    assert len(gaps) == 300
    assert max(g[0] for g in gaps) < 1e-3
    assert max(g[1] for g in gaps) < 1e-3


def test_a_missing_package_is_named_with_its_fix_and_nothing_runs(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "zenoh", None)  # `import zenoh` fails as if it were not installed
    sc = load_scenario("track_basic")
    with pytest.raises(MissingPartError, match="eclipse-zenoh.*pip install eclipse-zenoh"):
        run_scenario(sc, paths.SCENARIOS_DIR, quick(transport="zenoh", out=tmp_path / "run"))
    assert not (tmp_path / "run" / "log.csv").exists()


def test_kidnap_moves_the_car_and_guidance_replans(tmp_path):
    scn = scenario_copy(tmp_path, "track_basic", events={"kidnap": [{"time_s": 20.0, "to": [0, 0],
                                                                     "heading_deg": 0.0}]})
    sc = load_scenario(scn)
    # the kidnap target: a point of the planned path well ahead of where the car is at 20 s
    ref = run_scenario(sc, tmp_path, quick(transport="inprocess", out=tmp_path / "ref", max_ticks=1))
    import numpy as np
    from cosim.report.run_files import read_paths
    xy = read_paths(tmp_path / "ref")[0][1]
    k = int(0.7 * len(xy))
    heading = math.degrees(math.atan2(xy[k + 20, 1] - xy[k, 1], xy[k + 20, 0] - xy[k, 0]))
    scn = scenario_copy(tmp_path, "track_basic", events={"kidnap": [{"time_s": 20.0, "to": [float(xy[k, 0]),
                                                                     float(xy[k, 1])], "heading_deg": heading}]})
    res = run_scenario(load_scenario(scn), scenario_folder(scn), quick(transport="inprocess", out=tmp_path / "run"))
    s = res.summary
    assert [e["event"] for e in s["events"]] == ["kidnap"]
    assert s["replans"] and s["replans"][0]["ok"] and s["replans"][0]["tick"] > 200
    assert res.reached_goal, s["end_reason"]
    log = read_log(tmp_path / "run" / "log.csv")
    i = int(np.argmax(log["event"] == "kidnap"))
    assert math.hypot(log["x_m"][i] - xy[k, 0], log["y_m"][i] - xy[k, 1]) < 0.5
    assert ref.summary["ticks"] == 1


@pytest.mark.slow
@pytest.mark.parametrize("name", ["track_basic", "campus_gps_pedestrians", "campus_lights_stops"])
def test_shipped_scenarios_reach_their_goals(tmp_path, name):
    res = run_scenario(load_scenario(name), scenario_folder(name), quick(transport="inprocess", out=tmp_path / "run"))
    s = res.summary
    assert res.reached_goal, (s["end_reason"], s["warnings"])
    assert s["red_lights_run"] == 0 and s["stop_signs_run"] == 0
    assert s["cross_track_error_max_m"] < 1.0
    assert s["energy_used_J"] > 0 and s["distance_driven_m"] > 0.9 * s["plan"]["distance_m"]
    assert s["final_orientation_error_deg"] < 30.0
    # every shipped map has a net: planned along its lanes (planner mode auto), and the car keeps them
    assert s["collisions"] == 0 and s["cross_track_error_rms_m"] <= 0.05
    assert s["lane_offset_rms_m"] is not None and s["lane_offset_rms_m"] < 0.3 and s["lane_offset_max_m"] < 1.6


@pytest.mark.slow
def test_ctrl_c_stops_every_child_and_keeps_the_log(tmp_path):
    from cosim.bus.zenoh_session import free_loopback_endpoint

    scn = scenario_copy(tmp_path, "track_basic", transport={"endpoint": free_loopback_endpoint()})
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "cosim.cli", "run", str(scn), "--out", str(out), "--real-time",
                             "--no-plots", "--no-animation", "--no-progress"],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            if (out / "log.csv").is_file() and (out / "log.csv").read_text().count("\n") > 1:
                break
            assert proc.poll() is None, proc.communicate()
            time.sleep(0.1)
        children = _descendants_of(proc.pid)
        assert len([c for c in children.values() if " node " in c]) == 4
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130 and "interrupted" in err
    for pid in children:
        assert not Path(f"/proc/{pid}").exists() or "zombie" in Path(f"/proc/{pid}/status").read_text()
    assert len(read_log(out / "log.csv")["tick"]) >= 50
    import json
    assert json.loads((out / "summary.json").read_text())["end_reason"] == "interrupted"


@pytest.mark.slow
def test_a_failure_before_tick_0_still_leaves_a_summary(tmp_path):
    from cosim.bus.zenoh_session import free_loopback_endpoint

    # the external guidance node never comes; on a busy machine a child node may also miss the 5 s, and
    # then the error names it too
    scn = scenario_copy(tmp_path, "track_basic", transport={"startup_timeout_s": 5.0,
                                                             "external_nodes": ["guidance"]})
    with pytest.raises(NodeError, match=r"node\(s\) ([a-z]+, )*guidance(, [a-z]+)* did not join within 5 s"):
        run_scenario(load_scenario(scn), scenario_folder(scn),
                     quick(transport="zenoh", out=tmp_path / "run", endpoint=free_loopback_endpoint()))
    import json
    s = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert s["end_reason"] == "error" and "guidance" in s["error"] and "did not join" in s["error"]
    assert s["ticks"] == 0


def test_wet_road_sets_mu_for_its_window(tmp_path):
    scn = scenario_copy(tmp_path, "track_basic", events={"wet_road": [{"start_time_s": 2.0, "end_time_s": 5.0,
                                                                       "mu": 0.5}]})
    run_scenario(load_scenario(scn), scenario_folder(scn),
                 quick(transport="inprocess", out=tmp_path / "run", max_ticks=80))
    log = read_log(tmp_path / "run" / "log.csv")
    wet = (log["time_s"] >= 2.0 - 1e-9) & (log["time_s"] < 5.0 - 1e-9)
    assert set(log["mu"][wet]) == {0.5} and set(log["mu"][~wet]) == {0.7} and wet.sum() == 30


def test_an_empty_battery_ends_the_run(tmp_path):
    scn = scenario_copy(tmp_path, "track_basic", vehicle={"energy_J": 20000.0})
    res = run_scenario(load_scenario(scn), scenario_folder(scn), quick(transport="inprocess", out=tmp_path / "run"))
    assert res.end_reason == "energy" and not res.reached_goal
    assert res.summary["energy_left_J"] <= 0.0 and res.summary["sim_time_s"] < 60.0


def test_scenario_copy_keeps_working_away_from_its_folder(tmp_path):
    """The run folder's scenario.toml resolves the same map and FMU as the original file."""
    from cosim.scenario import load_scenario, resolve_map_dir, write_scenario_toml

    root = Path(__file__).resolve().parent.parent
    sc = load_scenario(root / "scenarios" / "track_heavy_car.toml")
    write_scenario_toml(sc, root / "scenarios", tmp_path / "scenario.toml")
    copy = load_scenario(tmp_path / "scenario.toml")
    assert Path(copy.vehicle.fmu) == (root / "fmu" / "build" / "dynamic-bicycle-fmi2.fmu").resolve()
    assert resolve_map_dir(copy, tmp_path).resolve() == resolve_map_dir(sc, root / "scenarios").resolve()
    assert copy.vehicle.variables == sc.vehicle.variables


def test_a_busy_loopback_port_of_our_own_is_chosen_again_and_a_named_one_is_refused(tmp_path):
    import socket

    from cosim.bus.zenoh_session import open_session

    scn = scenario_copy(tmp_path, "track_basic")
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        busy = f"tcp/127.0.0.1:{s.getsockname()[1]}"
        holder = open_session(listen=[free_loopback_endpoint()])  # a second, Zenoh-held port for the named case
        try:
            scn = scenario_copy(tmp_path, "track_basic", transport={"endpoint": busy})
            res = run_scenario(load_scenario(scn), scenario_folder(scn),
                               quick(transport="zenoh", out=tmp_path / "run", max_ticks=5))
            assert res.summary["transport_detail"]["endpoint"] != busy  # only our children needed to know it
            with pytest.raises(MissingPartError, match=r"cannot listen on .*: the port is in use") as e:
                run_scenario(load_scenario(scn), scenario_folder(scn),
                             quick(transport="zenoh", out=tmp_path / "named", max_ticks=5, endpoint=busy))
            assert ".rs" not in str(e.value) and e.value.exit_code == 3
        finally:
            holder.close()
