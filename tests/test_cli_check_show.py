"""`cosim check`, `cosim show` and `cosim import seed` through the console entry point (exit codes, messages)."""

from __future__ import annotations

import sys
from pathlib import Path

import cv2
import pytest

from conftest import require_shared
from cosim.cli import main

ROOT = Path(__file__).resolve().parent.parent
CAMPUS = ROOT / "maps" / "campus"


def run_cli(monkeypatch, capsys, *args: str) -> tuple[int, str, str]:
    monkeypatch.setattr(sys, "argv", ["cosim", *args])
    with pytest.raises(SystemExit) as e:
        main()
    out = capsys.readouterr()
    return int(e.value.code or 0), out.out, out.err


def write_scenario(tmp_path: Path, body: str) -> Path:
    p = tmp_path / "s.toml"
    p.write_text(f'map = "{CAMPUS}"\n' + body)
    return p


GOOD_ROUTE = "[route]\ncheckpoints = [[60.0, 147.5], [140.0, 147.5]]\n"


@pytest.mark.parametrize("body, needles", [
    ("[route\ncheckpoints = 1\n", ["not valid TOML"]),
    (GOOD_ROUTE + "[vehicle]\nmax_speed_kmh = \"fast\"\n", ["vehicle.max_speed_kmh", "fast"]),
    (GOOD_ROUTE + "[vehicle]\nmax_sped_kmh = 20\n", ["vehicle.max_sped_kmh", "unknown field"]),
    (GOOD_ROUTE + "[simulation]\ndt_s = -0.1\n", ["simulation.dt_s", "greater than 0"]),
    ("[route]\ncheckpoints = [[60.0, 147.5], [100.0, 100.0]]\n",
     ["route.checkpoints[1] (100.00, 100.00) is off the road", "nearest lane centre at", "heading"]),
    ("[route]\ncheckpoints = [[60.0, 147.5], [900.0, 100.0]]\n", ["route.checkpoints[1]", "outside the map"]),
    (GOOD_ROUTE + "[[events.pedestrians]]\nstart = [-30.0, 10.0]\n", ["events.pedestrians[0].start", "outside the map"]),
    (GOOD_ROUTE + "[vehicle]\nfmu = \"nowhere/car.fmu\"\n", ["vehicle.fmu", "nowhere/car.fmu", "no such file"]),
])
def test_check_errors_exit_2_and_name_file_and_field(tmp_path, monkeypatch, capsys, body, needles):
    p = write_scenario(tmp_path, body)
    code, out, err = run_cli(monkeypatch, capsys, "check", str(p))
    assert code == 2
    assert str(p) in err
    for n in needles:
        assert n in err, (n, err)


def test_check_of_a_missing_map_or_file(tmp_path, monkeypatch, capsys):
    p = tmp_path / "m.toml"
    p.write_text('map = "no_such_map"\n' + GOOD_ROUTE)
    code, _, err = run_cli(monkeypatch, capsys, "check", str(p))
    assert code == 2 and "'no_such_map' is not a map folder" in err
    code, _, err = run_cli(monkeypatch, capsys, "check", str(tmp_path / "absent.toml"))
    assert code == 2 and "no such file" in err


@pytest.mark.parametrize("name", sorted(p.stem for p in (ROOT / "scenarios").glob("*.toml")))
def test_shipped_scenarios_check_ok(monkeypatch, capsys, name):
    from cosim.scenario import load_scenario

    map_name = load_scenario(name).map
    net = ROOT / "sumo_nets" / map_name / f"{map_name}.net.xml"
    code, out, err = run_cli(monkeypatch, capsys, "check", name)
    if not net.is_file() and not net.with_suffix(".xml.gz").is_file():
        # until the net is built, that is the one (actionable) error
        assert code == 2 and "has no SUMO net" in err and "cosim import drawing" in err
        assert err.count("\n  ") == 1
        pytest.skip(f"{net} not built yet")
    assert code == 0, err
    assert "map:" in out and "route:" in out and "ok:" in out


def test_check_names_a_missing_package_and_its_fix(tmp_path, monkeypatch, capsys):
    p = write_scenario(tmp_path, GOOD_ROUTE)
    monkeypatch.setitem(sys.modules, "tqdm", None)  # as if tqdm were not installed
    code, _, err = run_cli(monkeypatch, capsys, "check", str(p))
    assert code == 2
    assert "the progress bar needs the Python package tqdm" in err and "pip install tqdm" in err


def test_show_writes_a_png_of_the_map_size(tmp_path, monkeypatch, capsys):
    out_png = tmp_path / "campus.png"
    code, out, _ = run_cli(monkeypatch, capsys, "show", "campus_lights_stops", "--out", str(out_png))
    assert code == 0 and "3 checkpoints" in out
    img = cv2.imread(str(out_png), cv2.IMREAD_COLOR)
    assert img.shape == (1500, 1500, 3)
    # seed colours: a road cell is grey, a speed-zone cell cyan (BGR in OpenCV)
    assert tuple(img[1499 - 1250, 750]) == (128, 128, 128)  # (150, 250) m: avenue, plain road
    assert tuple(img[1499 - 1300, 1100]) == (255, 255, 0)  # (220, 260) m: speed zone, cyan
    # the start checkpoint (60, 147.5) m is drawn as a white diamond
    assert tuple(img[1499 - 737, 300]) == (255, 255, 255)
    # a small map is enlarged by an integer factor; a bare map name works too
    code, out, _ = run_cli(monkeypatch, capsys, "show", "track", "--out", str(tmp_path / "t.png"))
    assert code == 0 and cv2.imread(str(tmp_path / "t.png")).shape == (1250, 750, 3)


def test_show_errors(tmp_path, monkeypatch, capsys):
    code, _, err = run_cli(monkeypatch, capsys, "show", "nothing_like_this", "--out", str(tmp_path / "x.png"))
    assert code == 2 and "neither a map" in err
    code, _, err = run_cli(monkeypatch, capsys, "show", "track", "--out", str(tmp_path / "x.jpg"))
    assert code == 2 and "PNG" in err


def test_import_seed_cli_into_out_dir(tmp_path, monkeypatch, capsys):
    folder = require_shared("seed_maps", "car_track")
    code, out, err = run_cli(monkeypatch, capsys, "import", "seed", str(folder), "--name", "car_track",
                             "--out-dir", str(tmp_path), "--no-net")
    assert code == 0, err
    assert "SUMO net: not built" in out and not (tmp_path / "sumo_nets").exists()
    assert (tmp_path / "maps" / "car_track" / "grid.png").is_file()
    assert (tmp_path / "scenarios" / "car_track.toml").is_file()
    assert "676 x 1156 cells" in out
    # the scenario it wrote passes every check except the (not yet built) SUMO net
    code, out, err = run_cli(monkeypatch, capsys, "check", str(tmp_path / "scenarios" / "car_track.toml"))
    assert "route:     3 checkpoints" in out
    assert code == 2 and err.count("\n  ") == 1 and "has no SUMO net" in err


def test_check_warns_about_a_heading_across_the_road(tmp_path, monkeypatch, capsys):
    p = write_scenario(tmp_path, "[route]\ncheckpoints = [[60.0, 147.5], [140.0, 147.5]]\nstart_heading_deg = 90.0\n")
    code, out, err = run_cli(monkeypatch, capsys, "check", str(p))
    assert "warning:" in err and "route.start_heading_deg = 90 deg: the road ends" in err
    assert "route.end_heading_deg" not in err


def test_check_warns_about_a_pedestrian_walking_off_the_map(tmp_path, monkeypatch, capsys):
    p = write_scenario(tmp_path, GOOD_ROUTE + "[[events.pedestrians]]\nstart = [5.0, 150.0]\nheading_deg = 180.0\n")
    code, out, err = run_cli(monkeypatch, capsys, "check", str(p))
    assert "warning:" in err and "events.pedestrians[0] walks off the map" in err
