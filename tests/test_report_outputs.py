"""Run outputs: the CSV log (lossless, flushed as it goes), summary figures and keys, plots and animation."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from cosim.master import RunOptions, run_scenario
from cosim.report.outputs import write_figures
from cosim.report.runlog import COLUMNS, FLOAT_COLUMNS, INT_COLUMNS, TEXT_COLUMNS, LogRow, RunLog, read_log
from cosim.report.summary import rule_violations
from cosim.scenario import load_scenario, scenario_folder
from cosim.world.codes import Code

RUN_KEYS = ("reached_goal", "sim_time_s", "ticks", "wall_time_s", "real_time_factor", "distance_driven_m",
            "cross_track_error_rms_m", "cross_track_error_max_m", "estimate_error_rms_m", "estimate_error_max_m",
            "final_orientation_error_deg", "collisions", "red_lights_run", "stop_signs_run", "energy_used_J",
            "energy_left_J", "transport", "seed", "run_id")
PLAN_KEYS = ("distance_m", "predicted_duration_s", "mean_velocity_kmh", "speed_kmh", "initial_orientation_error_deg",
             "final_orientation_error_deg", "plan_time_s", "n_samples", "sample_spacing_m", "checkpoints_skipped",
             "on_road")


def _row(rng, tick):
    floats = tuple(float(v) for v in rng.normal(size=len(FLOAT_COLUMNS)) * 1e3)
    ints = tuple(int(v) for v in rng.integers(0, 3, size=len(INT_COLUMNS)))
    return LogRow(tick, *floats, *ints, "red_light, then go", "r", "")


def test_log_is_lossless_and_readable_before_close(tmp_path):
    rng = np.random.default_rng(0)
    log = RunLog(tmp_path / "log.csv", flush_every=10)
    rows = [_row(rng, k) for k in range(25)]
    for row in rows:
        log.append(row)
    early = read_log(tmp_path / "log.csv")  # a crash now keeps the two flushed blocks
    assert len(early["tick"]) == 20
    log.close()
    back = read_log(tmp_path / "log.csv")
    assert list(back) == list(COLUMNS) and len(back["tick"]) == 25
    for name in FLOAT_COLUMNS:
        assert [v.hex() for v in back[name]] == [getattr(r, name).hex() for r in rows]
    assert back["reason"][3] == "red_light; then go"  # no separator inside a cell
    assert list(back["done"]) == [float(r.done) for r in rows]
    assert set(TEXT_COLUMNS) <= set(back)


def _synthetic(zones, codes, lights, v, dt=0.1):
    n = len(zones)
    log = {"front_zone": np.asarray(zones, float), "front_code": np.asarray(codes, float),
           "front_light": np.asarray(lights, dtype=object), "v_mps": np.asarray(v, float),
           "tick": np.arange(n, dtype=float)}
    return rule_violations(log, dt)


def test_red_lights_counted_on_entry_while_red():
    L = int(Code.TRAFFIC_LIGHT)
    zones = [0, 0, 3, 3, 3, 0, 0, 3, 3, 0]
    codes = [1, 1, L, L, L, 1, 1, L, L, 1]
    lights = ["", "", "r", "g", "g", "", "", "g", "r", ""]  # first entry on red, second on green
    assert _synthetic(zones, codes, lights, [5.0] * 10) == (1, 0)


def test_stop_signs_counted_when_not_stopped_before_or_in_the_zone():
    S = int(Code.STOP_SIGN)
    n = 300
    zones = [0] * n
    codes = [1] * n
    for i in range(150, 160):
        zones[i], codes[i] = 4, S
    moving = [3.0] * n
    assert _synthetic(zones, codes, [""] * n, moving) == (0, 1)
    stopped = list(moving)
    stopped[120] = 0.0  # stopped 3 s before the zone
    assert _synthetic(zones, codes, [""] * n, stopped) == (0, 0)
    long_ago = list(moving)
    long_ago[20] = 0.0  # a stop 13 s earlier does not count
    assert _synthetic(zones, codes, [""] * n, long_ago) == (0, 1)


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    res = run_scenario(load_scenario("track_basic"), scenario_folder("track_basic"),
                       RunOptions(transport="inprocess", out=out, progress=False, plots=False, animation=False,
                                  max_ticks=120))
    return out, res


def test_summary_has_the_design_keys_and_agrees_with_the_log(short_run):
    out, res = short_run
    s = json.loads((out / "summary.json").read_text())
    for k in RUN_KEYS:
        assert k in s, k
    for k in PLAN_KEYS:
        assert k in s["plan"], k
    log = read_log(out / "log.csv")
    assert s["ticks"] == 120 and math.isclose(s["sim_time_s"], 12.0)
    assert log["time_s"][0] == 0.0 and math.isclose(log["time_s"][-1], 11.9)
    assert s["end_reason"] == "max_ticks" and s["reached_goal"] is False
    assert s["energy_left_J"] < log["energy_J"][-1]  # one more FMU step after the last row
    err = np.hypot(log["est_x_m"] - log["x_m"], log["est_y_m"] - log["y_m"])
    assert math.isclose(s["estimate_error_max_m"], float(err.max()))
    steps = np.hypot(np.diff(log["x_m"]), np.diff(log["y_m"]))
    assert s["distance_driven_m"] >= steps.sum() and s["distance_driven_m"] < steps.sum() + 1.0
    assert s["real_time_factor"] > 1 and s["wall_time_s"] > 0
    for name in ("sensors", "navigation", "control"):
        st = s["node_step_time_s"][name]
        assert 0 < st["mean_s"] <= st["max_s"] and 0 < st["p99_s"] <= st["max_s"]
    assert math.isclose(sum(v["share"] for v in s["tick_breakdown"].values()), 1.0, rel_tol=1e-9)
    assert (out / "scenario.toml").is_file() and (out / "plan_paths.csv").is_file()
    assert load_scenario(out / "scenario.toml").simulation.seed == s["seed"]


@pytest.mark.slow
def test_plots_and_animation_are_written(short_run):
    out, _ = short_run
    assert write_figures(out, plots=True, animation=True) == []
    for name in ("path_map.png", "errors.png", "speed_steering.png", "covariance.png", "energy.png", "events.png"):
        assert (out / name).stat().st_size > 5000, name
    anim = [p for p in out.glob("animation.*")]
    assert len(anim) == 1 and anim[0].stat().st_size > 10000
    if anim[0].suffix == ".gif":
        import imageio.v2 as imageio
        frames = imageio.mimread(anim[0])
        n, shape = len(frames), frames[0].shape
    else:
        import imageio_ffmpeg
        n, _ = imageio_ffmpeg.count_frames_and_secs(str(anim[0]))
        reader = imageio_ffmpeg.read_frames(str(anim[0]))
        meta = next(reader)
        shape = meta["size"][::-1]
        reader.close()
    assert n == 120  # a short run: every tick is a frame
    assert shape[0] >= 600 and shape[1] >= 300 + 200  # overview + the zoom/gauge panel


def test_traffic_is_kept_for_the_animation(tmp_path):
    from cosim.report.run_files import read_traffic

    res = run_scenario(load_scenario("campus_gps_pedestrians"), scenario_folder("campus_gps_pedestrians"),
                       RunOptions(transport="inprocess", out=tmp_path, progress=False, plots=False, animation=True,
                                  max_ticks=250))
    assert res.summary.get("report_problems") is None
    frames = read_traffic(tmp_path)
    log = read_log(tmp_path / "log.csv")
    assert sorted(frames) == list(range(250))
    counts = np.array([len(frames[k][1]) for k in range(250)])
    assert np.array_equal(counts, log["n_persons"]) and counts.max() > 0
    assert (tmp_path / "animation.mp4").is_file() or (tmp_path / "animation.gif").is_file()
