"""The outcome report (report.md): time per control reason, where the time against the plan went, lights and stop
signs met, energy per km; every reason and flag defined in the README."""

from __future__ import annotations

import re

import numpy as np
import pytest

from cosim.control.rules import REASON_PRIORITY
from cosim.paths import PROJECT_ROOT
from cosim.report.outcome import (FLAG_WORDS, REASON_WORDS, build_outcome, outcome_markdown, outcome_text,
                                  reason_words)
from cosim.report.runlog import FLAG_COLUMNS
from cosim.world.codes import Code

DT = 0.1


def _log(reasons, v, x=None, front_code=None, front_zone=None, front_light=None):
    n = len(reasons)
    # the log holds the position each tick starts from: row k + 1 is v[k] * dt past row k
    x = np.concatenate([[0.0], np.cumsum(np.asarray(v, float))[:-1]]) * DT if x is None else np.asarray(x, float)
    zeros = np.zeros(n)
    log = {"tick": np.arange(n, dtype=float), "time_s": np.arange(n) * DT, "x_m": x, "y_m": zeros.copy(),
           "v_mps": np.asarray(v, float), "reason": np.asarray(reasons, dtype=object),
           "front_code": np.asarray(front_code if front_code is not None else zeros, float),
           "front_zone": np.asarray(front_zone if front_zone is not None else zeros, float),
           "front_light": np.asarray(front_light if front_light is not None else [""] * n, dtype=object),
           "event": np.asarray([""] * n, dtype=object)}
    for f in FLAG_COLUMNS:
        log[f] = zeros.copy()
    return log


def test_time_per_reason_and_where_the_time_against_the_plan_went():
    # 10 s cruising at 5 m/s, 5 s standing at a red light, 5 s cruising: 100 m in 20 s; planned 100 m in 16 s
    reasons = ["cruise"] * 100 + ["red_light"] * 50 + ["cruise"] * 50
    v = [5.0] * 100 + [0.0] * 50 + [5.0] * 50
    L = int(Code.TRAFFIC_LIGHT)
    codes = [0] * 155 + [L] * 10 + [0] * 35
    zones = [0] * 155 + [4] * 10 + [0] * 35
    lights = [""] * 155 + ["g"] * 10 + [""] * 35
    log = _log(reasons, v, front_code=codes, front_zone=zones, front_light=lights)
    dist = float(np.sum(np.hypot(np.diff(log["x_m"]), 0))) + 5.0 * DT
    summary = {"plan": {"predicted_duration_s": 16.0, "distance_m": 100.0}, "distance_driven_m": dist,
               "energy_used_J": 36000.0, "contacts": [], "contacts_by_kind": {"road_edge": 0}, "scenario": "s",
               "end_reason": "goal", "reached_goal": True, "red_lights_run": 0, "stop_signs_run": 0}
    o = build_outcome(summary, log, {4: "light_main"})
    by = {r.reason: r for r in o.reasons}
    assert by["cruise"].seconds == pytest.approx(15.0) and by["red_light"].seconds == pytest.approx(5.0)
    assert by["cruise"].share == pytest.approx(0.75) and by["red_light"].share == pytest.approx(0.25)
    # the plan's 6.25 m/s: each cruising second at 5 m/s loses 0.2 s, the standing ones a whole second
    assert by["red_light"].lost_s == pytest.approx(5.0)
    assert by["cruise"].lost_s == pytest.approx(15.0 * 0.2, abs=0.05)
    assert sum(r.lost_s for r in o.reasons) + o.distance_difference_s == pytest.approx(20.0 - 16.0)
    [wait] = o.red_light_waits
    assert wait.time_s == pytest.approx(10.0) and wait.duration_s == pytest.approx(5.0)
    assert wait.name == "light_main" and wait.detail == "stood"
    assert o.energy_Wh_per_km == pytest.approx(10.0 / (dist / 1000.0))
    md = outcome_markdown(o)
    assert "| waiting at red light | 5.0" in md and "25.0 %" in md and "light_main" in md
    assert "+4.0 s" in md and "Wh/km" in md
    assert "waiting at red light 5.0 s (25 %)" in outcome_text(o)


def test_a_stop_sign_is_stopped_at_or_run():
    S = int(Code.STOP_SIGN)
    n = 200
    v = [3.0] * 80 + [0.0] * 25 + [3.0] * 95
    codes = [0] * 110 + [S] * 10 + [0] * 80
    zones = [0] * 110 + [2] * 10 + [0] * 80
    o = build_outcome({"plan": {}}, _log(["cruise"] * n, v, front_code=codes, front_zone=zones), {2: "stop_east"})
    [stop] = o.stop_signs
    assert stop.detail == "stopped" and stop.duration_s == pytest.approx(2.5) and stop.name == "stop_east"
    o = build_outcome({"plan": {}}, _log(["cruise"] * n, [3.0] * n, front_code=codes, front_zone=zones))
    assert o.stop_signs[0].detail.startswith("NOT stopped")


def test_a_reason_control_adds_later_shows_up_by_its_name():
    o = build_outcome({"plan": {"predicted_duration_s": 1.0, "distance_m": 1.0}},
                      _log(["cruise"] * 5 + ["zipper_merge"] * 5, [1.0] * 10))
    assert [r.reason for r in o.reasons] == ["cruise", "zipper_merge"]
    assert reason_words("zipper_merge") == "zipper merge"


def test_the_readme_defines_every_control_reason_and_every_flag():
    readme = (PROJECT_ROOT / "README.md").read_text()
    section = readme[readme.index("### Control reasons"):]
    for reason in REASON_PRIORITY:
        assert reason in REASON_WORDS, f"report/outcome.py: no words for control reason {reason!r}"
        assert re.search(rf"\| `{reason}` \|", section), f"README: control reason {reason!r} is not defined"
    for flag in FLAG_COLUMNS:
        assert flag in FLAG_WORDS
        assert re.search(rf"\| `{flag}` \|", section), f"README: flag {flag!r} is not defined"
