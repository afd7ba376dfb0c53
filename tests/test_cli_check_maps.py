"""`cosim check` on maps people bring: a SUMO configuration's material is checked as a run checks it, and a
plan that leaves the road (a drawn road narrower than the car) fails the check, through the console entry
point (exit codes, messages)."""

from __future__ import annotations

import pytest

from cosim.world.drawing_import import import_drawing
from cosim.world.sumo_import import import_sumocfg

from conftest import run_cli
from sumo_helpers import grid_demand, write_rect_drawing, write_sumocfg


@pytest.fixture(scope="module")
def cfg_map(tmp_path_factory):
    folder = grid_demand(tmp_path_factory.mktemp("check_material"), end_s=60.0)
    return import_sumocfg(write_sumocfg(folder), "demo", out_root=folder / "out")


def test_check_and_run_refuse_a_broken_or_missing_route_file_of_the_maps_material(cfg_map, tmp_path, monkeypatch,
                                                                                   capsys):
    scenario = tmp_path / "s.toml"
    scenario.write_text(f'map = "{cfg_map.map_dir}"\n[route]\ncheckpoints = [[20.0, 98.4], [180.0, 98.4]]\n')
    code, out, err = run_cli(monkeypatch, capsys, "check", str(scenario))
    assert code == 0, err
    assert "the map's SUMO material: 2 route file(s), 1 additional file(s)" in out
    cars = cfg_map.net_file.parent / "sumo" / "cars.rou.xml"
    saved = cars.read_bytes()
    try:
        # broken XML: check says which file, where, and the fix
        cars.write_text('<routes>\n    <vehicle id="cfgcar0" depart="0.00">\n</routes>\n')
        code, out, err = run_cli(monkeypatch, capsys, "check", str(scenario))
        text = " ".join(err.split())
        assert code == 2 and "ok:" not in out, (out, err)
        assert str(scenario) in text and "map 'demo'" in text
        assert f"route file of map 'demo' (listed in {cfg_map.net_file.parent / 'sumo_material.json'}) {cars}" in text
        assert "not well-formed XML (line 3" in text and "fix or re-export the file" in text
        assert "re-import the map with `cosim import sumocfg demo.sumocfg --name demo --force`" in text
        assert err.count("\n  ") == 1  # the one problem: the rest of the scenario checks
        # the run refuses it with the same words (one check, shared), before it plans or writes a log
        run_out = tmp_path / "run"
        code, _, run_err = run_cli(monkeypatch, capsys, "run", str(scenario), "--transport", "inprocess",
                                   "--no-plots", "--no-animation", "--no-progress", "--out", str(run_out))
        assert code == 2
        assert f"route file of map 'demo' (listed in {cfg_map.net_file.parent / 'sumo_material.json'}) {cars}: " \
               "not well-formed XML (line 3" in " ".join(run_err.split())
        assert not (run_out / "log.csv").exists()
        # a file gone
        cars.unlink()
        code, _, err = run_cli(monkeypatch, capsys, "check", str(scenario))
        text = " ".join(err.split())
        assert code == 2 and f"lists the route file {cars}, which is not there" in text
        assert "`cosim import sumocfg demo.sumocfg --name demo --force`" in text
    finally:
        cars.write_bytes(saved)
    code, _, err = run_cli(monkeypatch, capsys, "check", str(scenario))
    assert code == 0, err


@pytest.fixture(scope="module")
def narrow_map(tmp_path_factory):
    """A drawn L: a 3.0 m road east along y = 20 m, bending north at x = 80 m. Its net has a 1.5 m lane each
    way, so a car 1.508 m wide on a lane centre stands 0.75 m from the road's edge."""
    root = tmp_path_factory.mktemp("narrow")
    w = 3.0
    src = write_rect_drawing(root / "src", 100.0, {"east": (5.0, 20.0 - w / 2, 80.0 + w / 2, 20.0 + w / 2),
                                                   "north": (80.0 - w / 2, 20.0 - w / 2, 80.0 + w / 2, 95.0)})
    return import_drawing(src, "narrow", out_root=root / "out")


def test_check_fails_when_the_plan_leaves_a_road_narrower_than_the_car(narrow_map, tmp_path, monkeypatch, capsys):
    # on the lane centres, headings from the lanes: every check before the plan passes
    scenario = tmp_path / "narrow.toml"
    scenario.write_text(f'map = "{narrow_map.map_dir}"\n[route]\ncheckpoints = [[10.0, 19.25], [80.75, 85.0]]\n')
    code, out, err = run_cli(monkeypatch, capsys, "check", str(scenario))
    text = " ".join(err.split())
    assert code == 2, (out, err)
    assert "ok:" not in out and "on road: NO" in out
    assert "route:     2 checkpoints" in out and "start heading 0 deg" in out
    assert err.count("\n  ") == 1  # the plan is the one problem
    assert f"{scenario}: plan: the planned path is not on the road; it first comes 0.80 m from the road's edge " \
           "at (10.00, 19.25), 0.0 m along it, where the car needs 0.95 m (half its width 0.75 m + " \
           "planner.position_margin_m 0.20 m; narrowest" in text
    assert "widen the road in the map's source and re-import the map" in text
    # the same route on the same road drawn 5 m wide (2.5 m lanes) checks
    wide = write_rect_drawing(tmp_path / "wide", 100.0, {"east": (5.0, 17.5, 82.5, 22.5),
                                                         "north": (77.5, 17.5, 82.5, 95.0)})
    m = import_drawing(wide, "wide", out_root=tmp_path / "out")
    scenario.write_text(f'map = "{m.map_dir}"\n[route]\ncheckpoints = [[10.0, 18.75], [81.25, 85.0]]\n')
    code, out, err = run_cli(monkeypatch, capsys, "check", str(scenario))
    assert code == 0, err
    assert "on road: yes" in out and "ok:" in out
