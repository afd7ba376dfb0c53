"""Sweep files: parsing, expansion into runs, dotted overrides through the scenario model (pure)."""

from __future__ import annotations

import pytest

from cosim.scenario import load_scenario, scenario_to_dict
from cosim.sweep.results import columns_of, flatten_scalars, run_row
from cosim.sweep.spec import SweepError, apply_overrides, expand, parse_spec, point_key, set_dotted

ISSUE_FORM = '''
base = "track_basic"          # a scenario name or path
seeds = 4                     # simulation.seed = 1..4 for every point
[axes]
"traffic.vehicles_per_hour" = [0, 60]
'''


def test_the_issue_form_expands_to_axis_values_times_seeds():
    spec = parse_spec(ISSUE_FORM)
    assert spec.scenarios == ("track_basic",)
    assert spec.seeds == (1, 2, 3, 4)
    points = expand(spec)
    assert len(points) == 8
    assert [(p.axis_values["traffic.vehicles_per_hour"], p.seed) for p in points] == [
        (0, 1), (0, 2), (0, 3), (0, 4), (60, 1), (60, 2), (60, 3), (60, 4)]
    assert [p.index for p in points] == list(range(8))
    assert len({p.name for p in points}) == 8
    assert points[5].name == "0005_track_basic_vehicles_per_hour=60_seed2"
    assert points[5].overrides == {"traffic.vehicles_per_hour": 60, "simulation.seed": 2}


def test_two_axes_a_scenario_list_fixed_values_and_listed_seeds():
    spec = parse_spec('scenarios = ["track_basic", "track_heavy_car"]\nseeds = [3, 9]\ntransport = "zenoh"\n'
                      '[set]\n"simulation.end_time_s" = 20.0\n'
                      '[axes]\n"traffic.vehicles_per_hour" = [0, 150, 300]\n"events.dry_mu" = [0.7, 0.5]\n')
    points = expand(spec)
    assert len(points) == 2 * 3 * 2 * 2
    assert spec.transport == "zenoh"
    assert {p.scenario for p in points} == {"track_basic", "track_heavy_car"}
    assert all(p.overrides["simulation.end_time_s"] == 20.0 for p in points)
    assert {p.seed for p in points} == {3, 9}


@pytest.mark.parametrize("text, words", [
    ('seeds = 2\n', ["base", "scenarios"]),
    ('base = "track_basic"\nseed = 2\n', ["unknown key", "seed"]),
    ('base = "track_basic"\nseeds = 0\n', ["seeds", "count >= 1"]),
    ('base = "track_basic"\nseeds = [1, 1]\n', ["repeat"]),
    ('base = "track_basic"\n[axes]\n"traffic.vehicles_per_hour" = []\n', ["non-empty list"]),
    ('base = "track_basic"\n[axes]\n"simulation.seed" = [1, 2]\n', ["seeds = N"]),
    ('base = "track_basic"\ntransport = "carrier pigeon"\n', ["transport", "inprocess"]),
    ('base = "track_basic"\n[set]\n"a.b" = 1\n[axes]\n"a.b" = [1]\n', ["both in [set] and [axes]"]),
    ('base = "track_basic"\nseeds = \n', ["not valid TOML"]),
])
def test_bad_sweep_files_name_the_key(text, words):
    with pytest.raises(SweepError) as e:
        parse_spec(text, source="my.toml")
    assert "my.toml" in str(e.value)
    for w in words:
        assert w in str(e.value)


def test_overrides_go_through_the_scenario_model():
    base = scenario_to_dict(load_scenario("track_basic"))
    data = apply_overrides(base, {"traffic.vehicles_per_hour": 150, "simulation.seed": 7,
                                  "vehicle.fmu": "../fmu/build/dynamic-bicycle-fmi2.fmu"}, where="t")
    assert data["traffic"]["vehicles_per_hour"] == 150.0
    assert data["simulation"]["seed"] == 7
    assert data["vehicle"]["fmu"].endswith("dynamic-bicycle-fmi2.fmu")
    assert base["simulation"]["seed"] == 1  # the base is left alone
    with pytest.raises(SweepError, match="vehicles_per_hour"):
        apply_overrides(base, {"traffic.vehicles_per_hour": -5}, where="t")


def test_an_unknown_dotted_name_is_an_error_naming_it():
    base = scenario_to_dict(load_scenario("track_basic"))
    with pytest.raises(SweepError) as e:
        apply_overrides(base, {"traffic.vehicles_per_hr": 5}, where="t")
    assert "'traffic.vehicles_per_hr'" in str(e.value) and "vehicles_per_hour" in str(e.value)
    with pytest.raises(SweepError, match="no field 'trafic'"):
        apply_overrides(base, {"trafic.vehicles_per_hour": 5}, where="t")
    with pytest.raises(SweepError, match="is a value, not a table"):
        apply_overrides(base, {"simulation.seed.x": 5}, where="t")
    with pytest.raises(SweepError, match="list of 0 item"):
        apply_overrides(base, {"events.wet_road.0.mu": 0.3}, where="t")


def test_list_items_by_index():
    data = {"events": {"wet_road": [{"mu": 0.5}, {"mu": 0.4}]}}
    set_dotted(data, "events.wet_road.1.mu", 0.2)
    assert data["events"]["wet_road"] == [{"mu": 0.5}, {"mu": 0.2}]


def test_point_key_ignores_the_transport_only():
    base = scenario_to_dict(load_scenario("track_basic"))
    other = apply_overrides(base, {"transport.kind": "inprocess"}, where="t")
    assert point_key(base) == point_key(other)
    assert point_key(base) != point_key(apply_overrides(base, {"simulation.seed": 2}, where="t"))


def test_table_rows_hold_axis_values_status_and_every_scalar_key():
    spec = parse_spec(ISSUE_FORM)
    p = expand(spec)[5]
    summary = {"reached_goal": True, "duration_s": 12.5, "plan": {"distance_m": 3.0}, "warnings": ["w"],
               "stp": {"stp": 0.05, "source": "cache"}, "replans": [{"tick": 3}]}
    row = run_row(p, {"status": "done", "run_id": "abc", "summary": summary, "attempts": 1, "run_dir": "/x"})
    assert row["traffic.vehicles_per_hour"] == 60 and row["seed"] == 2 and row["status"] == "done"
    assert row["plan.distance_m"] == 3.0 and row["stp.stp"] == 0.05 and row["duration_s"] == 12.5
    assert "warnings" not in row and "replans" not in row
    cols = columns_of([row], ["traffic.vehicles_per_hour"])
    assert cols[:6] == ["index", "name", "scenario", "seed", "traffic.vehicles_per_hour", "status"]
    assert flatten_scalars({"a": {"b": {"c": 1}}, "l": [1]}) == {"a.b.c": 1}


def test_a_bad_field_fails_the_sweep_before_anything_runs(tmp_path):
    from cosim.sweep.runner import run_sweep

    spec = tmp_path / "bad.toml"
    spec.write_text('base = "track_basic"\nseeds = 2\n[axes]\n"traffic.vehicles_per_hr" = [0, 60]\n')
    with pytest.raises(SweepError, match="'traffic.vehicles_per_hr'"):
        run_sweep(spec, tmp_path / "out", progress=False)
    assert not (tmp_path / "out").exists()  # no folder, no engine, no run
    spec.write_text('base = "track_basic"\n[axes]\n"traffic.vehicles_per_hour" = [0, -1]\n')
    with pytest.raises(SweepError, match="vehicles_per_hour"):
        run_sweep(spec, tmp_path / "out", progress=False)
    assert not (tmp_path / "out").exists()
