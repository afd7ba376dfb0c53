"""`cosim plan --geojson`: the planned path as lon/lat on a georeferenced map (maps/campus)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from cosim.cli import main
from cosim.report.plan_plot import plan_scenario
from cosim.scenario import load_scenario, scenario_folder
from cosim.world.georef import latlon_to_world

ROOT = Path(__file__).resolve().parent.parent


def test_plan_writes_the_path_and_checkpoints_as_geojson(tmp_path, monkeypatch, capsys):
    out = tmp_path / "geo" / "campus.geojson"
    monkeypatch.setattr(sys, "argv", ["cosim", "plan", "campus_lights_stops", "--json", "--geojson", str(out)])
    with pytest.raises(SystemExit) as e:
        main()
    assert int(e.value.code or 0) == 0
    std = capsys.readouterr()
    figures = json.loads(std.out)
    assert f"geojson: {out}" in std.err
    gj = json.loads(out.read_text())
    assert gj["type"] == "FeatureCollection"
    line = gj["features"][0]
    assert line["geometry"]["type"] == "LineString" and line["properties"]["kind"] == "planned_path"
    assert line["properties"]["distance_m"] == pytest.approx(figures["distance_m"])
    assert line["properties"]["map"] == "campus" and line["properties"]["scenario"] == "campus_lights_stops"
    lonlat = np.asarray(line["geometry"]["coordinates"])
    assert len(lonlat) == figures["n_samples"]
    # the campus sits in Lisbon (the seed's IST campus reference points)
    assert np.all((lonlat[:, 0] > -9.142) & (lonlat[:, 0] < -9.136))
    assert np.all((lonlat[:, 1] > 38.734) & (lonlat[:, 1] < 38.739))

    sc = load_scenario("campus_lights_stops")
    grid, result = plan_scenario(sc, scenario_folder("campus_lights_stops"))
    back = latlon_to_world(grid.georeference, lonlat[:, ::-1])
    np.testing.assert_allclose(back, result.path.xy, atol=1e-6)   # the same path, exactly, in metres
    # GeoJSON length (great-circle) matches the planned distance in metres within 0.1 %
    lat = np.radians(lonlat[:, 1])
    dlat, dlon = np.diff(lat), np.diff(np.radians(lonlat[:, 0]))
    a = np.sin(dlat / 2) ** 2 + np.cos(lat[:-1]) * np.cos(lat[1:]) * np.sin(dlon / 2) ** 2
    length_m = float(np.sum(2 * 6_371_000.0 * np.arcsin(np.sqrt(a))))
    assert length_m == pytest.approx(figures["distance_m"], rel=1e-3)

    points = [f for f in gj["features"][1:] if f["geometry"]["type"] == "Point"]
    assert [p["properties"]["index"] for p in points] == list(range(len(sc.route.checkpoints)))
    cp_xy = latlon_to_world(grid.georeference, np.asarray([p["geometry"]["coordinates"][::-1] for p in points]))
    # the path's checkpoints: the scenario's, snapped onto their lanes' centre lines (lanes mode)
    np.testing.assert_allclose(cp_xy, result.path.checkpoints_xy, atol=1e-6)
    assert np.hypot(*(cp_xy - np.asarray(sc.route.checkpoints)).T).max() < 2.0


def test_a_folder_gets_a_file_named_after_the_scenario(tmp_path, monkeypatch, capsys):
    folder = tmp_path / "exports"
    folder.mkdir()
    monkeypatch.setattr(sys, "argv", ["cosim", "plan", "campus_gps_pedestrians", "--geojson", str(folder)])
    with pytest.raises(SystemExit) as e:
        main()
    assert int(e.value.code or 0) == 0
    assert json.loads((folder / "campus_gps_pedestrians_plan.geojson").read_text())["features"]
