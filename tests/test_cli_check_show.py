"""`cosim check`, `cosim show` and `cosim import seed` through the console entry point (exit codes, messages)."""

from __future__ import annotations

import sys
from pathlib import Path

import cv2
import numpy as np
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


def _find(img, bgr) -> np.ndarray:
    """(row, col) of every pixel of exactly this colour."""
    return np.argwhere(np.all(img == np.array(bgr, np.uint8), axis=2))


def test_show_a_scenario_cropped_to_its_route_with_axes_legend_and_lanes(tmp_path, monkeypatch, capsys):
    out_png = tmp_path / "campus.png"
    code, out, _ = run_cli(monkeypatch, capsys, "show", "campus_lights_stops", "--out", str(out_png))
    assert code == 0 and "3 checkpoints" in out
    # cropped to the planned route and 30 m around it: x 30..292, y 117..292 m of the 300 m x 300 m map
    assert "x 30..292, y 118..292 m shown" in out
    img = cv2.imread(str(out_png), cv2.IMREAD_COLOR)
    h, w = img.shape[:2]
    assert w > h  # the route's box is wider than tall, the whole map is square
    # axes: a white frame around the map, with tick labels in it
    assert (img[0, :] == 255).all() and (img[-1, :] == 255).all() and (img[:, 0] == 255).all()
    # the occupancy legend's swatches: every code on the map, in its colour (BGR)
    for bgr in ((255, 0, 0), (0, 0, 255), (0, 165, 255), (255, 255, 0)):  # light, stop, GPS breakup, speed zone
        assert len(_find(img, bgr)) > 100, bgr
    # the start (60, 147.5) m: a white diamond with its heading arrow (yellow) pointing east
    white = _find(img, (255, 255, 255))
    yellow = _find(img, (0, 255, 255))
    assert len(yellow) > 200
    # lane arrows are drawn in white on the grey road: many more white pixels than crosswalks alone give
    assert len(white) > 20000


def test_show_around_a_point_and_a_map_with_its_net(tmp_path, monkeypatch, capsys):
    code, out, err = run_cli(monkeypatch, capsys, "show", "campus", "--out", str(tmp_path / "a.png"),
                             "--around", "150,150", "--radius", "40")
    assert code == 0, err
    assert "x 110..190, y 110..190 m shown" in out and "no SUMO net" not in out
    img = cv2.imread(str(tmp_path / "a.png"))
    assert img.shape[0] > 800 and abs(img.shape[0] - img.shape[1]) < 0.2 * img.shape[0]
    code, out, _ = run_cli(monkeypatch, capsys, "show", "track", "--out", str(tmp_path / "t.png"))
    assert code == 0 and cv2.imread(str(tmp_path / "t.png")).shape[0] > 1250  # the map's 1250 px and the axes
    for args, needle in ((["--around", "150,150"], "--around needs --radius"), (["--radius", "5"], "--radius needs --around"),
                         (["--around", "x", "--radius", "5"], "give the centre as X,Y"),
                         (["--around", "5000,5000", "--radius", "5"], "lies outside map 'campus'")):
        code, _, err = run_cli(monkeypatch, capsys, "show", "campus", "--out", str(tmp_path / "b.png"), *args)
        assert code == 2 and needle in err, (args, err)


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


def test_check_fails_on_a_start_heading_against_its_lane_and_names_the_lane_centre(tmp_path, monkeypatch, capsys):
    # (60, 146.5) m stands in the eastbound lane of the south avenue; heading west is against it
    p = write_scenario(tmp_path, "[route]\ncheckpoints = [[60.0, 146.5], [190.0, 261.0]]\n"
                                 "start_heading_deg = 180.0\nend_heading_deg = 180.0\n")
    code, out, err = run_cli(monkeypatch, capsys, "check", str(p))
    assert code == 2, err
    assert "ok:" not in out
    assert "route.start_heading_deg = 180 deg is against the direction of lane" in err
    assert "nearest lane centre at (60.00, 146." in err and "heading 0 deg" in err
    assert "to drive 180 deg: lane centre at (60.00, 151.28), heading 180 deg" in err
    # the same without the heading: the lane's, and it checks
    p.write_text(p.read_text().replace("start_heading_deg = 180.0\n", ""))
    code, out, err = run_cli(monkeypatch, capsys, "check", str(p))
    assert code == 0, err
    assert "start heading 0 deg" in out and "on road: yes" in out
