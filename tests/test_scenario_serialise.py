"""The scenario's one serialiser: plain data for the bus (msgpack), the run id (JSON) and the run folder (TOML)."""

from __future__ import annotations

import json
import math

from cosim import paths
from cosim.bus import codec
from cosim.master import compute_run_id
from cosim.scenario import (load_scenario, resolve_map_dir, resolve_net_file, scenario_for_toml, scenario_from_dict,
                            scenario_to_dict, write_scenario_toml)

#: a wet road that never dries: end_time_s is infinite
FOREVER_WET = {"events": {"wet_road": [{"start_time_s": 3.0, "mu": 0.5}]}}


def test_a_description_saying_infinity_keeps_its_words_and_gets_a_run_id():
    sc = scenario_from_dict({"map": "track", "description": "Infinity and beyond: -Infinity, NaN", **FOREVER_WET})
    assert scenario_to_dict(sc)["description"] == "Infinity and beyond: -Infinity, NaN"
    run_id = compute_run_id(sc, resolve_map_dir(sc, None), resolve_net_file(sc, None), None)
    assert len(run_id) == 16 and int(run_id, 16) >= 0


def test_infinity_stays_a_float_through_msgpack_json_and_toml(tmp_path):
    sc = scenario_from_dict({"map": "track", **FOREVER_WET})
    data = scenario_to_dict(sc)
    end = data["events"]["wet_road"][0]["end_time_s"]
    assert isinstance(end, float) and math.isinf(end)

    over_the_bus = codec.decode(codec.encode(data))
    assert over_the_bus == data and scenario_from_dict(over_the_bus) == sc

    as_json = json.loads(json.dumps(data, sort_keys=True))  # the text the run id hashes
    assert as_json == data and scenario_from_dict(as_json) == sc

    write_scenario_toml(sc, None, tmp_path / "scenario.toml")
    assert "end_time_s = inf" in (tmp_path / "scenario.toml").read_text()
    assert load_scenario(tmp_path / "scenario.toml") == sc


def test_every_shipped_scenario_round_trips_through_its_plain_data():
    for f in sorted(paths.SCENARIOS_DIR.glob("*.toml")):
        sc = load_scenario(f)
        assert scenario_from_dict(scenario_to_dict(sc)) == sc, f.name


def test_the_toml_copy_makes_the_marked_path_fields_absolute_and_drops_none(tmp_path):
    (tmp_path / "maps" / "mine").mkdir(parents=True)
    (tmp_path / "maps" / "mine" / "grid.json").write_text("{}")
    sc = scenario_from_dict({"map": "maps/mine", "vehicle": {"fmu": "cars/my.fmu"},
                             "traffic": {"route_file": "demand.rou.xml"},
                             "transport": {"zenoh_config": "/etc/zenoh.json5"}})
    d = scenario_for_toml(sc, tmp_path)
    assert d["map"] == str(tmp_path.resolve() / "maps" / "mine")
    assert d["vehicle"]["fmu"] == str(tmp_path.resolve() / "cars" / "my.fmu")
    assert d["traffic"]["route_file"] == str(tmp_path.resolve() / "demand.rou.xml")
    assert d["transport"]["zenoh_config"] == "/etc/zenoh.json5"  # already absolute
    assert "grid_spacing_m" not in d["planner"]  # None is not written (TOML has no null)
    # a map that is a name under maps/ (no such folder beside the scenario) and the built-in FMU stay as they are
    d = scenario_for_toml(scenario_from_dict({"map": "campus"}), tmp_path)
    assert d["map"] == "campus" and d["vehicle"]["fmu"] == "builtin"
    # without a folder nothing is rewritten
    assert scenario_for_toml(sc, None)["vehicle"]["fmu"] == "cars/my.fmu"
