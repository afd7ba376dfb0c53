"""Drawn maps: annotation parsing, pixel<->world<->lat/lon round trips, rasterisation rules."""

from __future__ import annotations

import copy
import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from cosim.world import Code, OccupancyGrid
from cosim.world.drawn import (DrawingError, build_drawn_map, drawing_from_dict, load_drawing,
                               rasterise_drawing, render_drawing_image)
from cosim.world.georef import latlon_to_world, world_to_latlon
from cosim.world.raster import points_in_polygon, polygon_area_px, polygon_mask, thick_polyline_px

ROOT = Path(__file__).resolve().parent.parent


def small_annotation() -> dict:
    """A 40 x 30 px sketch: one horizontal road, a vertical road crossing it, overlapping marks."""
    return {
        "format": "gnc-cosim-drawing", "format_version": 1, "name": "small",
        "size_px": {"width": 40, "height": 30},
        "scale": {"metres_per_pixel": 0.5},
        "roads": [
            {"id": "ew", "polygon": [[0, 10], [39, 10], [39, 19], [0, 19]]},
            {"id": "ns", "polygon": [[15, 0], [24, 0], [24, 29], [15, 29]]},
        ],
        "crosswalks": [{"id": "cw", "polygon": [[2, 8], [6, 8], [6, 21], [2, 21]]}],
        "traffic_lights": [{"id": "tl", "polygon": [[5, 10], [9, 10], [9, 14], [5, 14]]}],
        "speed_limits": [{"id": "slow", "limit_kmh": 15, "polygon": [[30, 10], [39, 10], [39, 19], [30, 19]]}],
        "gps_breakups": [{"id": "shade", "polygon": [[15, 0], [30, 0], [30, 5], [15, 5]]}],
        "buildings": [{"id": "b1", "polygon": [[28, 22], [38, 22], [38, 28], [28, 28]], "height_m": 40}],
    }


def test_point_in_polygon_edges_count_and_concave_shapes():
    square = np.array([[0, 0], [4, 0], [4, 4], [0, 4]], float)
    pts = np.array([[2, 2], [0, 0], [4, 2], [2, 4], [4.0001, 2], [-0.1, -0.1], [5, 5]])
    assert points_in_polygon(pts, square).tolist() == [True, True, True, True, False, False, False]
    # concave "L" shape: the notch is outside
    ell = np.array([[0, 0], [6, 0], [6, 2], [2, 2], [2, 6], [0, 6]], float)
    assert points_in_polygon(np.array([[1, 5], [5, 1], [4, 4], [2, 2], [3, 3]]), ell).tolist() == [
        True, True, False, True, False]
    assert polygon_area_px(ell) == pytest.approx(20.0)


def test_polygon_mask_counts_centres_and_clips_to_image():
    m = polygon_mask(np.array([[1, 1], [3, 1], [3, 2], [1, 2]]), (5, 6))
    assert m.sum() == 6 and m[1:3, 1:4].all()
    # half outside the image: clipped, no error
    m2 = polygon_mask(np.array([[-10, -10], [2, -10], [2, 2], [-10, 2]]), (5, 6))
    assert m2.sum() == 9 and m2[:3, :3].all()
    # a rotated square (diamond) of "radius" 3 around (5, 5): centres with |dx|+|dy| <= 3
    diamond = np.array([[5, 2], [8, 5], [5, 8], [2, 5]], float)
    rr, cc = np.mgrid[0:11, 0:11]
    expected = (np.abs(cc - 5) + np.abs(rr - 5)) <= 3
    assert np.array_equal(polygon_mask(diamond, (11, 11)), expected)


def test_thick_polyline_has_the_width_asked():
    poly = thick_polyline_px(np.array([[10.0, 10.0], [50.0, 10.0], [50.0, 40.0]]), 3.0)
    m = polygon_mask(poly, (60, 70))
    # straight part: 7 pixel centres across (rows 7..13), corner filled (mitre)
    assert m[7:14, 20].all() and not m[6, 20] and not m[14, 20]
    assert m[7:14, 47:54].all()


def test_rasterise_union_marks_override_and_breakup_last():
    d = drawing_from_dict(small_annotation())
    g = rasterise_drawing(d)
    assert g.shape == (30, 40) and g.resolution_m == 0.5
    assert g.origin_xy_m == (0.0, 29 * 0.5)
    # union of the two roads
    assert g.codes[12, 30] != Code.OFF_ROAD and g.codes[2, 20] != Code.OFF_ROAD
    assert g.codes[2, 5] == Code.OFF_ROAD
    # crosswalk drawn wider than the road: only road cells take code 2
    assert (g.codes[10:20, 2:7][:, :3] == Code.CROSSWALK).all()
    assert g.codes[8, 3] == Code.OFF_ROAD and g.codes[20, 3] == Code.OFF_ROAD
    # the light overlaps the crosswalk on columns 5..6 and wins there (later mark)
    assert (g.codes[10:15, 5:10] == Code.TRAFFIC_LIGHT).all()
    assert (g.codes[15:20, 5:7] == Code.CROSSWALK).all()
    # breakup is painted last, over road only (ns road is columns 15..24)
    assert (g.codes[0:6, 15:25] == Code.GPS_BREAKUP).all() and (g.codes[0:6, 25:31] == Code.OFF_ROAD).all()
    # zones: one per mark polygon, zone_index agrees with the codes
    assert [z.name for z in g.zones] == ["cw", "tl", "slow", "shade"]
    assert [z.code for z in g.zones] == [2, 3, 7, 6]
    assert g.zones[2].speed_limit_kmh == 15.0 and g.zones[0].speed_limit_kmh is None
    for z in g.zones:
        assert np.all(g.codes[g.zone_index == z.index] == z.code)
    assert np.all((g.zone_index == 0) == np.isin(g.codes, [Code.OFF_ROAD, Code.ROAD]))
    # the zone polygons are in world metres: crosswalk corner [2, 8] -> (1.0, (29-8)*0.5)
    assert g.zones[0].polygon_xy_m[0] == pytest.approx((1.0, 10.5))


def test_mark_outside_every_road_is_an_error_naming_it():
    ann = small_annotation()
    ann["stop_signs"] = [{"id": "lonely_stop", "polygon": [[30, 24], [34, 24], [34, 27], [30, 27]]}]
    with pytest.raises(DrawingError, match="stop_signs polygon 'lonely_stop'.*outside every road"):
        rasterise_drawing(drawing_from_dict(ann))


@pytest.mark.parametrize("mutate, message", [
    (lambda a: a.pop("scale"), "scale must give"),
    (lambda a: a["scale"].update(metres_per_pixel=-1), "metres_per_pixel must be a number > 0"),
    (lambda a: a["roads"][0].pop("id"), r"roads\[0\]: needs an 'id'"),
    (lambda a: a["roads"][1].update(id="ew"), "id already used"),
    (lambda a: a["speed_limits"][0].pop("limit_kmh"), "needs 'limit_kmh'"),
    (lambda a: a["crosswalks"][0].update(polygon=[[1, 2], [3, 4]]), "at least 3"),
    (lambda a: a["crosswalks"][0].update(polygon=[[1, 2], [3, "x"], [4, 4]]), r"polygon\[1\]"),
    (lambda a: a.update(colour="red"), "unknown field"),
    (lambda a: a.update(roads=[]), "roads is empty"),
])
def test_bad_annotations_name_the_entry(mutate, message):
    ann = copy.deepcopy(small_annotation())
    mutate(ann)
    with pytest.raises(DrawingError, match=message):
        drawing_from_dict(ann, where="x.json")


def two_point_annotation() -> dict:
    ann = small_annotation()
    # 0.5 m/px at latitude 38.7: 10 px east = 5 m, 20 px north = 10 m
    lat0, lon0 = 38.7, -9.14
    dlat = np.degrees(10.0 / 6_371_000.0)
    dlon = np.degrees(5.0 / (6_371_000.0 * np.cos(np.radians(lat0))))
    ann["scale"] = {"two_points": [{"px": [5, 25], "lat_deg": lat0, "lon_deg": lon0},
                                   {"px": [15, 5], "lat_deg": lat0 + dlat, "lon_deg": lon0 + dlon}]}
    return ann


def test_two_point_scale_and_latlon_round_trip():
    d = drawing_from_dict(two_point_annotation())
    assert d.metres_per_pixel == pytest.approx(0.5, rel=1e-5)
    g = rasterise_drawing(d)
    assert g.georeference["kind"] == "two_points"
    rng = np.random.default_rng(3)
    px = rng.uniform([0, 0], [39, 29], size=(200, 2))
    xy = d.pixel_to_world(px)
    assert np.allclose(d.world_to_pixel(xy), px, atol=1e-9)
    # pixel -> world agrees with the grid's own transform (cells at integer pixels)
    rc = np.round(px[:, ::-1])
    assert np.allclose(g.cell_to_world(rc), d.pixel_to_world(rc[:, ::-1]))
    ll = world_to_latlon(g.georeference, xy)
    assert np.allclose(latlon_to_world(g.georeference, ll), xy, atol=1e-6)
    # the reference pixels land on their own lat/lon
    ref = d.two_points[0]
    assert np.allclose(world_to_latlon(g.georeference, d.pixel_to_world(np.array(ref.px))),
                       [ref.lat_deg, ref.lon_deg], atol=1e-12)
    # north is up: a point higher in the image has a larger latitude
    assert world_to_latlon(g.georeference, [0, 10])[0] > world_to_latlon(g.georeference, [0, 0])[0]


def test_scale_and_two_points_must_agree():
    ann = two_point_annotation()
    ann["scale"]["metres_per_pixel"] = 0.5
    assert drawing_from_dict(ann).metres_per_pixel == 0.5
    ann["scale"]["metres_per_pixel"] = 0.6
    with pytest.raises(DrawingError, match="disagree"):
        drawing_from_dict(ann)


def test_build_from_folder_saves_a_grid_that_loads_back(tmp_path):
    ann = small_annotation()
    (tmp_path / "drawing.json").write_text(json.dumps(ann))
    g = build_drawn_map(tmp_path)
    g2 = OccupancyGrid.load(tmp_path)
    assert np.array_equal(g.codes, g2.codes) and np.array_equal(g.zone_index, g2.zone_index)
    assert [z.name for z in g2.zones] == ["cw", "tl", "slow", "shade"]
    # an image of the wrong size is refused
    import cv2
    ann["image"] = "map.png"
    (tmp_path / "drawing.json").write_text(json.dumps(ann))
    cv2.imwrite(str(tmp_path / "map.png"), np.zeros((10, 10, 3), np.uint8))
    with pytest.raises(DrawingError, match="does not match image"):
        load_drawing(tmp_path)
    cv2.imwrite(str(tmp_path / "map.png"), render_drawing_image(drawing_from_dict(ann)))
    assert load_drawing(tmp_path).image == "map.png"


def _make_maps_module():
    spec = importlib.util.spec_from_file_location("make_maps", ROOT / "maps" / "make_maps.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.slow
def test_make_maps_is_deterministic_and_matches_the_committed_maps(tmp_path):
    mm = _make_maps_module()
    assert mm.main(["--out", str(tmp_path)]) == 0
    import cv2
    for name in ("track", "campus"):
        new, old = tmp_path / name, ROOT / "maps" / name
        assert json.loads((new / "drawing.json").read_text()) == json.loads((old / "drawing.json").read_text())
        # grid.json: equal, light links included, except the net's provenance in `source` (its paths)
        g_new, g_old = (json.loads((d / "grid.json").read_text()) for d in (new, old))
        mine = ("kind", "annotation", "image", "format_version")
        assert {k: g_new["source"].get(k) for k in mine} == {k: g_old["source"].get(k) for k in mine}
        g_new.pop("source"), g_old.pop("source")
        assert g_new == g_old, name
        for f in ("grid.png", "zones.png"):
            a, b = (cv2.imread(str(d / f), cv2.IMREAD_UNCHANGED) for d in (new, old))
            assert a.dtype == b.dtype and np.array_equal(a, b), f"{name}/{f}"
        # the picture is anti-aliased: allow another OpenCV build to differ on a few edge pixels
        a, b = (cv2.imread(str(d / "map.png")).astype(int) for d in (new, old))
        assert a.shape == b.shape and np.mean(np.any(np.abs(a - b) > 8, axis=-1)) < 1e-3
    # and a rerun writes the same bytes (deterministic within one installation)
    assert mm.main(["--out", str(tmp_path / "again"), "--only", "track"]) == 0
    for f in ("drawing.json", "grid.json", "grid.png", "zones.png", "map.png"):
        assert (tmp_path / "again" / "track" / f).read_bytes() == (tmp_path / "track" / f).read_bytes()


def test_generated_maps_have_the_promised_content():
    track = OccupancyGrid.load(ROOT / "maps" / "track")
    assert track.resolution_m == 0.2 and track.extent_m == pytest.approx((150.0, 250.0))
    assert sorted(z.code for z in track.zones) == [2, 3, 4, 7]
    # a closed circuit with a ring: one road region; off-road splits into outside, the two inner
    # fields of the loop (cut by the spurs and the ring) and the ring's island
    import cv2
    road = (track.codes != 0).astype(np.uint8)
    assert cv2.connectedComponents(road, connectivity=4)[0] - 1 == 1
    assert cv2.connectedComponents(1 - road, connectivity=4)[0] - 1 == 4
    assert track.lookup([[75.0, 165.0], [75.0, 190.0], [75.0, 140.0]]).tolist() == [0, 1, 1]
    campus = OccupancyGrid.load(ROOT / "maps" / "campus")
    assert campus.shape == (1500, 1500) and campus.resolution_m == 0.2
    # one connected street network; the avenues cut the map into 4 quadrants, each with a block inside
    road = (campus.codes != 0).astype(np.uint8)
    assert cv2.connectedComponents(road, connectivity=4)[0] - 1 == 1
    assert cv2.connectedComponents(1 - road, connectivity=4)[0] - 1 == 8
    codes = [z.code for z in campus.zones]
    assert codes.count(Code.CROSSWALK) >= 4 and codes.count(Code.TRAFFIC_LIGHT) >= 2
    assert codes.count(Code.STOP_SIGN) == 2 and codes.count(Code.SPEED_LIMIT) >= 1
    assert codes.count(Code.GPS_BREAKUP) == 2
    d = load_drawing(ROOT / "maps" / "campus")
    assert len(d.junctions) >= 6 and sum(bool(b.extra.get("tall")) for b in d.buildings) == 2
    # every light/stop names the junction it approaches, and that junction exists
    jids = {j["id"] for j in d.junctions}
    for p in d.traffic_lights + d.stop_signs:
        assert p.extra["junction"] in jids and "approach_heading_deg" in p.extra
    # road widths: avenues 10 m (50 cells across), streets 6 m (30 cells)
    col_avenue = campus.codes[499, :]  # row 499 = y 200 m crosses avenue x=150 and streets x=40, 260
    runs = np.diff(np.flatnonzero(np.diff(np.r_[0, col_avenue != 0, 0])))[::2]
    assert sorted(runs.tolist()) == [31, 31, 51]
    # the georeference reproduces 0.2 m/px
    ll = world_to_latlon(campus.georeference, [[0, 0], [100, 0]])
    from cosim.world.georef import haversine_m
    assert haversine_m(*ll[0], *ll[1]) == pytest.approx(100.0, rel=1e-4)


def test_a_sketch_with_an_anchor_is_georeferenced_at_that_pixel():
    ann = small_annotation()
    ann["anchor"] = {"px": [10, 20], "lat_deg": 52.0, "lon_deg": 4.5}
    d = drawing_from_dict(ann)
    g = rasterise_drawing(d)
    assert g.georeference["kind"] == "anchor" and d.metres_per_pixel == 0.5
    assert world_to_latlon(g.georeference, d.pixel_to_world(np.array([10.0, 20.0]))) == pytest.approx([52.0, 4.5])
    # written and read back, the annotation keeps it
    d2 = drawing_from_dict(json.loads(json.dumps(d.to_json())))
    assert d2.anchor == d.anchor and d2.georeference() == d.georeference()
    assert [p.id for p in d2.roads] == ["ew", "ns"] and d2.speed_limits[0].limit_kmh == 15
    assert np.array_equal(rasterise_drawing(d2).codes, g.codes)


def test_a_road_with_a_hole_makes_a_roundabout():
    ann = small_annotation()
    ann["roads"].append({"id": "roundabout", "polygon": [[20, 5], [35, 5], [35, 25], [20, 25]],
                         "holes": [[[24, 9], [31, 9], [31, 21], [24, 21]]]})
    d = drawing_from_dict(ann)
    g = rasterise_drawing(d)
    # inside the island: off-road, except where another road (ew, ns) passes
    island = np.zeros(g.shape, bool)
    island[9:22, 24:32] = True
    other = polygon_mask(d.roads[0].points_px, g.shape) | polygon_mask(d.roads[1].points_px, g.shape)
    assert np.all(g.codes[island & ~other] == Code.OFF_ROAD) and np.any(island & ~other)
    assert g.codes[7, 27] != Code.OFF_ROAD and g.codes[23, 27] != Code.OFF_ROAD  # the ring itself
    img = render_drawing_image(d)
    assert tuple(img[15, 28]) != tuple(img[7, 27])
    assert drawing_from_dict(d.to_json()).roads[2].holes_px[0].shape == (4, 2)
    bad = small_annotation()
    bad["crosswalks"][0]["holes"] = [[[3, 9], [4, 9], [4, 10]]]
    with pytest.raises(DrawingError, match="'holes' only belong to roads"):
        drawing_from_dict(bad)
