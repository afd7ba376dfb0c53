"""Values that once passed `cosim check` and failed only at run time (hung, ate memory, crashed in SUMO).

Each is refused by both `cosim check` and `cosim run` with the field's name, exit 2, before any run work.
"""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path

import pytest
import tomli_w

from conftest import run_cli

from cosim import paths
from cosim.scenario import MAX_CHECKPOINTS, ScenarioError, scenario_from_dict

BASE = tomllib.loads((paths.SCENARIOS_DIR / "track_basic.toml").read_text())
BASE["map"] = str(paths.MAPS_DIR / BASE["map"])
INF, NAN = float("inf"), float("nan")

CASES = [
    # (section, field, value, the field named, words of the message)
    ("traffic", "vehicles_per_hour", INF, ["finite"]),
    ("traffic", "vehicles_per_hour", 1e12, ["10000", "SUMO cannot insert"]),
    ("traffic", "persons_per_hour", 20000.0, ["10000"]),
    ("simulation", "seed", 2**31, ["2147483647", "SUMO takes seeds"]),
    ("simulation", "seed", 2**62, ["2147483647"]),
    ("vehicle", "collision_threshold_m", INF, ["finite"]),
    ("route", "start_heading_deg", NAN, ["finite"]),
    ("route", "end_heading_deg", INF, ["finite"]),
    ("vehicle", "max_speed_kmh", INF, ["finite"]),
    ("vehicle", "max_speed_kmh", 1e9, ["250"]),
    ("simulation", "dt_s", NAN, ["finite"]),
]


def write_scenario(path: Path, section: str, key: str, value) -> Path:
    data = copy.deepcopy(BASE)
    data.setdefault(section, {})[key] = value
    path.write_text(tomli_w.dumps(data))
    return path


@pytest.mark.parametrize("command", ["check", "run"])
@pytest.mark.parametrize("section, key, value, words", CASES, ids=[f"{c[1]}={c[2]:.3g}" for c in CASES])
def test_a_bad_value_is_refused_by_check_and_run(tmp_path, monkeypatch, capsys, command, section, key, value, words):
    p = write_scenario(tmp_path / "bad.toml", section, key, value)
    name = f"{section}.{key}"
    out_dir = tmp_path / "run"
    extra = ["--out", str(out_dir), "--transport", "inprocess"] if command == "run" else []
    code, _, err = run_cli(monkeypatch, capsys, command, str(p), *extra)
    assert code == 2, err
    assert name in err and str(p) in err, err
    for w in words:
        assert w in err, (w, err)
    assert not out_dir.exists()


@pytest.mark.parametrize("command", ["check", "run"])
def test_too_many_checkpoints_are_refused_with_the_cap(tmp_path, monkeypatch, capsys, command):
    points = [[15.0, 60.0 + 0.01 * i] for i in range(MAX_CHECKPOINTS + 1)]
    p = write_scenario(tmp_path / "many.toml", "route", "checkpoints", points)
    extra = ["--out", str(tmp_path / "run")] if command == "run" else []
    code, _, err = run_cli(monkeypatch, capsys, command, str(p), *extra)
    assert code == 2 and "route.checkpoints" in err and f"at most {MAX_CHECKPOINTS} items" in err
    assert f"{MAX_CHECKPOINTS + 1} items" in err and len(err) < 1000   # the list itself is not echoed


def test_bounds_are_inclusive_and_infinity_stays_allowed_where_it_means_something():
    sc = scenario_from_dict({"simulation": {"seed": 2**31 - 1}, "traffic": {"vehicles_per_hour": 10000.0},
                             "route": {"checkpoints": [[0.0, 0.0]] * MAX_CHECKPOINTS},
                             "events": {"wet_road": [{"start_time_s": 5.0}]}})
    assert sc.simulation.seed == 2**31 - 1 and sc.events.wet_road[0].end_time_s == float("inf")
    for bad in ({"events": {"wet_road": [{"end_time_s": float("nan")}]}},
                {"vehicle": {"parameters": {"c_drag": float("inf")}}},
                {"events": {"kidnap": [{"time_s": 1.0, "to": [0.0, float("nan")]}]}},
                {"events": {"pedestrians": [{"start": [0.0, 0.0], "heading_deg": float("inf")}]}}):
        with pytest.raises(ScenarioError):
            scenario_from_dict(bad)
