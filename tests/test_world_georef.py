"""Flat-earth georeference: world <-> lat/lon and GeoJSON export of a path."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cosim.world import OccupancyGrid
from cosim.world.georef import (GeoreferenceError, anchor_georeference, haversine_m, latlon_to_world,
                                path_to_geojson, two_points_georeference, world_to_latlon, write_geojson)

ROOT = Path(__file__).resolve().parent.parent


def test_haversine_matches_the_seed_ist_scale():
    # seed-maps.md section 5: 202.443 m between the IST references, 0.17633 m/px over 1148.06 px
    d = haversine_m(38.736798, -9.139866, 38.736258, -9.137637)
    assert d == pytest.approx(202.443, abs=1e-3)
    assert d / np.hypot(1458 - 363, 1194 - 849) == pytest.approx(0.1763345938465022, rel=1e-12)


def test_anchor_is_a_local_tangent_plane():
    g = anchor_georeference((10.0, 20.0), 45.0, 7.0)
    ll = world_to_latlon(g, np.array([[10.0, 20.0], [10.0, 120.0], [110.0, 20.0]]))
    assert ll[0] == pytest.approx([45.0, 7.0])
    # 100 m north / east are 100 m on the sphere (to flat-earth accuracy)
    assert haversine_m(*ll[0], *ll[1]) == pytest.approx(100.0, rel=1e-6)
    assert haversine_m(*ll[0], *ll[2]) == pytest.approx(100.0, rel=1e-4)
    assert ll[1, 0] > ll[0, 0] and ll[2, 1] > ll[0, 1]


def test_two_points_round_trip_and_validation():
    g = two_points_georeference((0.0, 0.0), (38.7, -9.2), (300.0, 200.0), (38.702, -9.196))
    xy = np.random.default_rng(0).uniform(-50, 350, size=(100, 2))
    assert np.allclose(latlon_to_world(g, world_to_latlon(g, xy)), xy, atol=1e-7)
    with pytest.raises(GeoreferenceError, match="differ in both x and y"):
        two_points_georeference((0.0, 0.0), (38.7, -9.2), (0.0, 200.0), (38.702, -9.196))
    with pytest.raises(GeoreferenceError, match="unknown georeference kind"):
        world_to_latlon({"kind": "utm"}, [0, 0])


def test_path_to_geojson_on_the_campus(tmp_path):
    grid = OccupancyGrid.load(ROOT / "maps" / "campus")
    path = np.array([[152.5, 20.0], [152.5, 140.0], [152.5, 245.0]])
    gj = path_to_geojson(grid, path, {"scenario": "x"})
    feat = gj["features"][0]
    assert gj["type"] == "FeatureCollection" and feat["geometry"]["type"] == "LineString"
    coords = np.array(feat["geometry"]["coordinates"])  # [lon, lat]
    assert coords.shape == (3, 2) and feat["properties"]["scenario"] == "x"
    assert np.all(np.diff(coords[:, 1]) > 0) and np.allclose(coords[:, 0], coords[0, 0])  # due north
    assert haversine_m(coords[0, 1], coords[0, 0], coords[-1, 1], coords[-1, 0]) == pytest.approx(225.0, rel=1e-4)
    back = latlon_to_world(grid.georeference, coords[:, ::-1])
    assert np.allclose(back, path, atol=1e-6)
    p = write_geojson(tmp_path / "route.geojson", gj)
    assert json.loads(p.read_text()) == gj


def test_path_to_geojson_needs_a_georeference():
    grid = OccupancyGrid.load(ROOT / "maps" / "track")
    with pytest.raises(GeoreferenceError, match="has no georeference"):
        path_to_geojson(grid, [[0, 0], [1, 1]])
