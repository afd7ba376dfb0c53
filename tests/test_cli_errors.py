"""Bad input through the `cosim` command: each case exits non-zero with one message naming the thing and the
fix, never a Python traceback, and fails before any run work (nothing half-written)."""

from __future__ import annotations

import gzip
import json
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from conftest import require_shared, run_cli
from cosim import paths
from cosim.world.grid import OccupancyGrid

ROOT = Path(__file__).resolve().parent.parent
COSIM = Path(sys.executable).parent / "cosim"


def scenario_copy(tmp_path: Path, name: str, **sections) -> Path:
    """A shipped scenario in tmp_path, its map and FMU as absolute paths, sections updated."""
    data = tomllib.loads((paths.SCENARIOS_DIR / f"{name}.toml").read_text())
    data["map"] = str(paths.MAPS_DIR / data["map"])
    fmu = data.get("vehicle", {}).get("fmu")
    if fmu and not fmu.startswith("builtin"):
        data["vehicle"]["fmu"] = str((paths.SCENARIOS_DIR / fmu).resolve())
    for section, values in sections.items():
        data.setdefault(section, {}).update(values)
    p = tmp_path / f"{name}.toml"
    p.write_text(tomli_w.dumps(data))
    return p


@pytest.fixture(scope="module")
def island_map(tmp_path_factory) -> Path:
    """A map folder with a main road and a road island it does not join (no SUMO net)."""
    root = tmp_path_factory.mktemp("island")
    codes = np.zeros((100, 200), np.uint8)
    codes[20:35, 10:190] = 1   # main road: y 32.5..40, x 5..95
    codes[65:80, 60:140] = 1   # the island: y 10..17.5, x 30..70
    OccupancyGrid(codes, 0.5, (0.0, 50.0), name="island").save(root / "maps" / "island")
    return root / "maps" / "island"


@pytest.fixture(scope="module")
def drawn_island_map(tmp_path_factory) -> Path:
    """A drawn map, with its SUMO net: a main road (y = 76 m) and an island road (y = 26 m) it does not join."""
    from cosim.world.drawing_import import import_drawing

    root = tmp_path_factory.mktemp("drawn_island")
    (root / "src").mkdir()
    (root / "src" / "drawing.json").write_text(json.dumps({
        "format": "gnc-cosim-drawing", "format_version": 1, "name": "islands",
        "size_px": {"width": 500, "height": 200}, "scale": {"metres_per_pixel": 0.5},
        "roads": [{"id": "main", "polygon": [[10, 40], [490, 40], [490, 54], [10, 54]]},
                  {"id": "island", "polygon": [[100, 140], [300, 140], [300, 154], [100, 154]]}]}))
    result = import_drawing(root / "src", "islands", out_root=root)
    assert result.net_file.is_file()
    return root / "maps" / "islands"


def island_scenario(tmp_path: Path, island_map: Path, goal: tuple[float, float]) -> Path:
    p = tmp_path / "island.toml"
    p.write_text(f'map = "{island_map}"\n[route]\ncheckpoints = [[10.0, 36.5], [{goal[0]}, {goal[1]}]]\n'
                 'start_heading_deg = 0.0\nend_heading_deg = 0.0\n[simulation]\nend_time_s = 1.0\n')
    return p


# ----------------------------------------------------------------------------- scenario files
@pytest.mark.parametrize("command", ["check", "plan", "run"])
@pytest.mark.parametrize("edit, needles", [
    (lambda t: t.replace("[route]", "[route"), ["not valid TOML", "line"]),
    (lambda t: t.replace("max_speed_kmh = 20.0", 'max_speed_kmh = "fast"'), ["vehicle.max_speed_kmh", "fast"]),
    (lambda t: t.replace("max_speed_kmh = 20.0", "max_speed_kmh = 20.0\nmax_sped_kmh = 3"),
     ["vehicle.max_sped_kmh", "unknown field", "spelling"]),
], ids=["malformed", "wrong-type", "unknown-field"])
def test_a_broken_scenario_file_is_named_with_its_field(tmp_path, monkeypatch, capsys, command, edit, needles):
    p = tmp_path / "bad.toml"
    p.write_text(edit((paths.SCENARIOS_DIR / "track_basic.toml").read_text()))
    out_dir = tmp_path / "run"
    extra = ["--out", str(out_dir)] if command == "run" else []
    code, _, err = run_cli(monkeypatch, capsys, command, str(p), *extra)
    assert code == 2 and str(p) in err
    for n in needles:
        assert n in err, (n, err)
    assert not out_dir.exists()


@pytest.mark.parametrize("command", ["check", "plan", "run"])
def test_a_checkpoint_off_the_road(tmp_path, monkeypatch, capsys, command):
    p = scenario_copy(tmp_path, "track_basic", route={"checkpoints": [[15.0, 60.0], [50.0, 120.0]]})
    extra = ["--out", str(tmp_path / "run"), "--transport", "inprocess", "--no-animation"] if command == "run" else []
    code, _, err = run_cli(monkeypatch, capsys, command, str(p), *extra)
    assert code == 2 and "(50.00, 120.00)" in err and "off the road" in err
    assert "route.checkpoints" in err or "move it onto a road" in err
    if command != "run":
        assert str(p) in err
    if command == "run":  # the run's folder keeps what was known: the scenario and a summary naming the error
        summary = json.loads((tmp_path / "run" / "summary.json").read_text())
        assert summary["end_reason"] == "error" and "off the road" in summary["error"]


@pytest.mark.parametrize("command", ["check", "plan", "run"])
def test_an_unreachable_goal_on_a_road_island(tmp_path, monkeypatch, capsys, drawn_island_map, command):
    p = tmp_path / "island.toml"
    p.write_text(f'map = "{drawn_island_map}"\n[route]\ncheckpoints = [[20.0, 76.0], [100.0, 26.0]]\n'
                 '[traffic]\nvehicles_per_hour = 0.0\npersons_per_hour = 0.0\n[simulation]\nend_time_s = 1.0\n')
    extra = ["--out", str(tmp_path / "run"), "--transport", "inprocess"] if command == "run" else []
    code, out, err = run_cli(monkeypatch, capsys, command, str(p), *extra)
    assert code == 2
    assert "checkpoint 1 at (100.00, 26.00) m cannot be reached" in err and "a road joins them" in err
    if command == "run":  # planning is before tick 0: the run folder has the scenario and the error, no log
        summary = json.loads((tmp_path / "run" / "summary.json").read_text())
        assert summary["end_reason"] == "error" and "cannot be reached" in summary["error"]
        assert summary["ticks"] == 0 and not (tmp_path / "run" / "log.csv").exists()
    else:
        assert str(p) in err
    if command == "check":
        assert "map:       islands" in out


def test_check_reports_the_plan_of_a_reachable_route(tmp_path, monkeypatch, capsys, island_map):
    p = island_scenario(tmp_path, island_map, goal=(90.0, 36.5))
    code, out, err = run_cli(monkeypatch, capsys, "check", str(p))
    assert "plan:      80." in out and "on road: yes" in out   # 80 m along the straight road
    assert code == 2 and err.count("\n  ") == 1 and "no SUMO net" in err  # the missing net is the one problem


def test_run_on_a_map_without_a_sumo_net_fails_before_any_work(tmp_path, monkeypatch, capsys, island_map):
    p = island_scenario(tmp_path, island_map, goal=(90.0, 36.5))
    code, _, err = run_cli(monkeypatch, capsys, "run", str(p), "--out", str(tmp_path / "run"))
    assert code == 3
    assert "map 'island' has no SUMO net" in err and str(tmp_path) in err and "cosim import osm" in err
    assert not (tmp_path / "run").exists()


# ----------------------------------------------------------------------------- OSM import
@pytest.mark.parametrize("name, content, needles", [
    ("truncated.osm", None, ["not valid OSM XML", "OSM API or Overpass"]),
    ("empty.osm", b"", ["not valid OSM XML"]),
    ("campus.osm.pbf", b"\x00\x00\x00\x0d\x0a\x09OSMHeader", ["PBF", "osmium"]),
    ("truncated.osm.gz", "gz", ["broken gzip", "again"]),
    ("absent.osm", False, ["not found"]),
])
def test_a_broken_osm_file(tmp_path, monkeypatch, capsys, osm_dir, name, content, needles):
    src = (osm_dir / "uce_quito.osm").read_bytes()
    f = tmp_path / name
    if content is None:
        f.write_bytes(src[:3000])
    elif content == "gz":
        f.write_bytes(gzip.compress(src)[:5000])
    elif content is not False:
        f.write_bytes(content)
    out_root = tmp_path / "out"
    code, _, err = run_cli(monkeypatch, capsys, "import", "osm", str(f), "--name", "broken",
                           "--out-root", str(out_root))
    assert code == 2 and name in err
    for n in needles:
        assert n in err, (n, err)
    assert not (out_root / "maps" / "broken").exists() and not (out_root / "sumo_nets" / "broken").exists()


# ----------------------------------------------------------------------------- a swapped FMU
@pytest.mark.parametrize("command", ["check", "run"])
def test_an_fmu_lacking_a_mapped_variable(tmp_path, monkeypatch, capsys, command):
    p = scenario_copy(tmp_path, "track_heavy_car", simulation={"end_time_s": 0.5})
    text = p.read_text()
    assert 'x = "pos_x"' in text
    p.write_text(text.replace('x = "pos_x"', 'x = "position_x"'))
    extra = ["--out", str(tmp_path / "run"), "--transport", "inprocess", "--no-animation"] if command == "run" else []
    code, _, err = run_cli(monkeypatch, capsys, command, str(p), *extra)
    assert code == 2
    assert "dynamic-bicycle-fmi2.fmu" in err and "'position_x'" in err and "[vehicle.variables] x =" in err
    assert "its outputs like it: 'pos_x'" in err   # the FMU's own names that look like it
    if command == "run":
        assert not (tmp_path / "run").exists()   # before any work: no planning, no folder


# ----------------------------------------------------------------------------- other commands
def test_gui_without_a_display_fails_before_any_work(tmp_path, monkeypatch, capsys):
    out = tmp_path / "run"
    code, _, err = run_cli(monkeypatch, capsys, "run", "track_basic", "--gui", "--out", str(out),
                           env={"DISPLAY": None, "WAYLAND_DISPLAY": None})
    assert code == 3 and "--gui needs a display" in err and "without --gui" in err
    assert not out.exists()


def test_show_of_a_map_that_does_not_exist(tmp_path, monkeypatch, capsys):
    code, _, err = run_cli(monkeypatch, capsys, "show", "no_such_map", "--out", str(tmp_path / "m.png"))
    assert code == 2 and "no_such_map" in err and "neither a map" in err and "grid.json" in err
    assert not (tmp_path / "m.png").exists()


def test_node_with_an_unknown_name(monkeypatch, capsys):
    code, _, err = run_cli(monkeypatch, capsys, "node", "navigaton", "--connect", "tcp/127.0.0.1:1")
    assert code == 2 and "unknown node 'navigaton'" in err and "navigation" in err


def test_geojson_of_a_map_without_georeference(tmp_path, monkeypatch, capsys):
    out = tmp_path / "p.geojson"
    code, _, err = run_cli(monkeypatch, capsys, "plan", "track_basic", "--geojson", str(out))
    assert code == 2 and "--geojson" in err and "'track'" in err and "no georeference" in err
    assert not out.exists()


def test_the_console_script_prints_the_message_without_a_traceback(tmp_path):
    """The installed `cosim` itself (not only main()): a bad input is one message and exit code 2."""
    p = tmp_path / "bad.toml"
    p.write_text('map = "track"\n[route\n')
    r = subprocess.run([str(COSIM), "check", str(p)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.startswith(f"error: {p}: not valid TOML")


def test_run_refuses_an_out_folder_holding_another_run(tmp_path, monkeypatch, capsys):
    out = tmp_path / "old_run"
    out.mkdir()
    (out / "summary.json").write_text('{"run_id": "old"}')
    code, _, err = run_cli(monkeypatch, capsys, "run", "track_basic", "--out", str(out))
    assert code == 2 and str(out) in err and "another run" in err and "new or empty folder" in err
    assert sorted(p.name for p in out.iterdir()) == ["summary.json"]   # the old run is untouched
    assert json.loads((out / "summary.json").read_text()) == {"run_id": "old"}


@pytest.mark.parametrize("command", ["osm", "drawing", "seed"])
def test_an_import_never_replaces_an_existing_map_without_force(tmp_path, monkeypatch, capsys, command):
    root = tmp_path / "root"
    (root / "maps" / "mine").mkdir(parents=True)
    (root / "maps" / "mine" / "grid.json").write_text("{}")
    src = {"osm": tmp_path / "new.osm", "drawing": ROOT / "maps" / "track", "seed": tmp_path / "seed"}[command]
    out_flag = "--out-dir" if command == "seed" else "--out-root"
    code, _, err = run_cli(monkeypatch, capsys, "import", command, str(src), "--name", "mine", out_flag, str(root))
    assert code == 2 and f"{root / 'maps' / 'mine'} already exists" in err and "--force" in err
    assert (root / "maps" / "mine" / "grid.json").read_text() == "{}"
    # with --force the import goes on (here to the next problem: the source is not there)
    if command != "drawing":
        code, _, err = run_cli(monkeypatch, capsys, "import", command, str(src), "--name", "mine", out_flag,
                               str(root), "--force")
        assert code == 2 and "already exist" not in err and ("not found" in err or "not a folder" in err)


@pytest.mark.slow
def test_a_drawn_map_is_rebuilt_in_its_own_folder(tmp_path, monkeypatch, capsys):
    import shutil

    own = tmp_path / "maps" / "track"
    shutil.copytree(ROOT / "maps" / "track", own)
    for _ in range(2):   # the second time its net exists too: still its own map
        code, out, err = run_cli(monkeypatch, capsys, "import", "drawing", str(own), "--name", "track",
                                 "--out-root", str(tmp_path))
        assert code == 0, err
    assert (tmp_path / "sumo_nets" / "track" / "track.net.xml").is_file()
    assert OccupancyGrid.load(own).shape == OccupancyGrid.load(ROOT / "maps" / "track").shape


@pytest.mark.parametrize("args", [
    ["show", "campus", "--out", "{blocked}/campus.png"],
    ["plan", "track_basic", "--plot", "{blocked}/plan.png"],
    ["plan", "campus_lights_stops", "--geojson", "{blocked}/plan.geojson"],
    ["run", "track_basic", "--out", "{blocked}/run", "--transport", "inprocess"],
], ids=["show", "plan-plot", "plan-geojson", "run-out"])
def test_an_output_path_that_cannot_be_written(tmp_path, monkeypatch, capsys, args):
    blocked = tmp_path / "a_file"   # a file where a folder should be
    blocked.write_text("")
    code, _, err = run_cli(monkeypatch, capsys, *[a.format(blocked=blocked) for a in args])
    assert code == 2 and str(blocked) in err and "check the path" in err
