"""Import sanity on a shipped OSM campus (real netconvert): narrow car lanes widened to exactly what the car
needs and counted by the lint; internal lanes painted as wide as the car's body sweeps on them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.world.lane_widening import min_car_lane_width_m, min_turn_radius_of, swept_width_m
from cosim.world.net_lanes import is_car_lane, read_net
from cosim.world.osm import import_osm

NARROW_WAY = "24211848"     # Bolivia, a two-way street of uce_quito.osm


def _with_width(src: str, way: str, width_m: float) -> str:
    i = src.index(f'<way id="{way}"')
    j = src.index("</way>", i)
    return src[:j] + f'  <tag k="width" v="{width_m}"/>\n  ' + src[j:]


def test_a_narrow_osm_street_is_widened_to_the_car_s_minimum_and_no_more(tmp_path, osm_dir):
    src = tmp_path / "narrow.osm"
    src.write_text(_with_width((osm_dir / "uce_quito.osm").read_text(), NARROW_WAY, 3.2))  # 1.6 m per lane
    res = import_osm(src, "narrow", resolution_m=1.0, out_root=tmp_path)
    assert min_car_lane_width_m() == pytest.approx(1.508 + 0.2 + 0.6)
    w = 2.31                  # that, up to the centimetre netconvert writes
    assert res.lint.lanes_widened >= 2 and res.lint.widened_to_m == pytest.approx(w)
    assert any(f"car lanes widened to {w:.2f} m" in line and line.endswith(f": {res.lint.lanes_widened}")
               for line in res.report_lines())
    net = read_net(res.net_file)
    widths = [l.getWidth() for e in net.getEdges() if e.getID().lstrip("-").startswith(NARROW_WAY)
              for l in e.getLanes() if is_car_lane(l)]
    assert widths and all(x == pytest.approx(w, abs=1e-9) for x in widths)
    # every other car lane kept its width (none narrower than the minimum remains)
    assert min(l.getWidth() for e in net.getEdges() for l in e.getLanes() if is_car_lane(l)) >= w - 1e-3


def test_the_unmodified_campus_needs_no_widening(tmp_path, osm_dir):
    res = import_osm(osm_dir / "uce_quito.osm", "q", resolution_m=1.0, out_root=tmp_path)
    assert res.lint.lanes_widened == 0


def test_swept_width_grows_in_tight_turns():
    straight = swept_width_m(math.inf)
    assert straight == pytest.approx(1.508 + 0.2)
    r = 3.0
    outer = math.hypot(r + 0.854, 2.766) - r
    assert swept_width_m(r) == pytest.approx(2 * outer) and swept_width_m(r) > swept_width_m(10.0) > straight
    arc = np.stack([5.0 * np.cos(np.linspace(0, 1.5, 20)), 5.0 * np.sin(np.linspace(0, 1.5, 20))], axis=1)
    assert min_turn_radius_of(arc) == pytest.approx(5.0, rel=1e-6)


def test_a_car_on_an_internal_lane_s_centre_is_on_the_road(tmp_path, osm_dir):
    from cosim.world.polyline import arc_length

    res = import_osm(osm_dir / "uce_quito.osm", "q", resolution_m=0.2, out_root=tmp_path)
    net, grid = read_net(res.net_file), res.grid
    n = 0
    for e in net.getEdges(withInternal=True):
        if e.getFunction() != "internal":
            continue
        for lane in e.getLanes():
            shp = np.asarray(lane.getShape())[:, :2]
            if not is_car_lane(lane) or len(shp) < 2 or arc_length(shp)[-1] < 1.0:
                continue
            half = 0.5 * swept_width_m(min_turn_radius_of(shp)) - grid.resolution_m
            d = np.diff(shp, axis=0)
            normal = np.stack([-d[:, 1], d[:, 0]], axis=1) / np.hypot(*d.T)[:, None]
            mid = 0.5 * (shp[:-1] + shp[1:])
            for side in (-1.0, 1.0):
                assert (grid.lookup(mid + side * half * normal) != 0).all(), lane.getID()
            n += 1
    assert n > 50


def test_bend_sweeps_band_the_sharp_bends_of_a_lane_and_its_exit_only():
    from cosim.world.lane_widening import DEFAULT_FRONT_OFFSET_M, bend_sweeps
    from cosim.world.polyline import arc_length

    straight = np.array([[0.0, 0.0], [10.0, 0.0], [20.0, 0.0], [30.0, 0.0]])
    assert bend_sweeps(straight, 3.2, 0.2) == []
    angles = np.radians(np.arange(0, 91, 10))
    gentle = np.c_[30.0 * np.sin(angles), 30.0 - 30.0 * np.cos(angles)]      # radius 30 m
    assert bend_sweeps(gentle, 3.2, 0.2) == []
    # a 3.2 m lane of the Quito campus (359888828#0_0) turning 70 deg in 5 m: the body came 1.6 m out
    quito = np.array([[576.0, 623.23], [575.07, 625.5], [573.02, 626.8], [570.93, 626.84], [564.3, 625.43]])
    bands = bend_sweeps(quito, 3.2, 0.2)
    assert len(bands) == 2
    for band_xy, width_m in bands:
        assert width_m == pytest.approx(3.2 + 0.4, abs=0.05)          # the sweep is about the lane: + a cell each side
    # the second band (about the vertex at 573.02) runs on past the next vertex, where the front overhung
    band_xy, _ = bands[1]
    s_quito = arc_length(quito)
    end_s = s_quito[2] + float(np.hypot(*(band_xy[-1] - quito[2])))
    assert end_s > s_quito[3] + 1.0
    # a right-angle corner between long legs (Montgomery's 576874878#2_0): a band near the corner only
    corner = np.array([[1523.0, 740.9], [1476.5, 728.2], [1506.2, 617.5]])
    (band_xy, width_m), = bend_sweeps(corner, 3.2, 0.2)
    assert width_m == pytest.approx(swept_width_m(2.2) + 0.4, abs=0.05)   # at the car's tightest turn
    assert float(arc_length(band_xy)[-1]) < 15.0 < float(arc_length(corner)[-1])
    assert DEFAULT_FRONT_OFFSET_M < float(arc_length(band_xy)[-1])
