"""The written pictures of a real run with a contact (track_basic, kidnapped onto the road edge at 3 s): the PNG
files and the animation are opened and their pixels checked: legends present, time axes spanning the run, the
contact marked where it happened, the animation's frame count matching its stated speed."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from cosim.master import RunOptions, run_scenario
from cosim.report.animation import (_load_animation_run, _lay_out, animation_frame, frame_count, playback)
from cosim.report.plots import write_plots
from cosim.scenario import load_scenario
from cosim.world.codes import CODE_COLOURS_RGB, Code

from test_master_loop import scenario_copy

TICKS = 150
KIDNAP_S = 3.0


@pytest.fixture(scope="module")
def contact_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("contact_run")
    # the track's west straight is 7 m wide round x = 15: at x = 11.9 the car's left side is off the road
    scn = scenario_copy(tmp, "track_basic", events={"kidnap": [{"time_s": KIDNAP_S, "to": [11.9, 80.0],
                                                                     "heading_deg": 90.0}]})
    out = tmp / "run"
    res = run_scenario(load_scenario(scn), scn.parent, RunOptions(progress=False, plots=True, animation=True,
                                                                   transport="inprocess", out=out, max_ticks=TICKS))
    summary = json.loads((out / "summary.json").read_text())
    assert summary["contacts"], "the kidnap must make a contact"
    return out, summary, res


def _rgb(path):
    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    assert img is not None, path
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


def _near(img, xy, half, rgb, tol=40):
    x, y = int(round(xy[0])), int(round(xy[1]))
    win = img[max(0, y - half):y + half + 1, max(0, x - half):x + half + 1].astype(int)
    return int(np.sum(np.all(np.abs(win - np.asarray(rgb)) <= tol, axis=-1)))


MAGENTA = (255, 0, 255)


def test_every_plot_is_written_at_its_size_and_spans_the_run(contact_run):
    out, summary, _ = contact_run
    layouts = write_plots(out)  # again, to have the layouts (same files)
    assert set(layouts) == {"path_map.png", "errors.png", "speed_steering.png", "covariance.png", "energy.png",
                            "events.png"}
    run_s = summary["ticks"] * 0.1
    for name, lay in layouts.items():
        img = _rgb(out / name)
        assert (img.shape[1], img.shape[0]) == lay.size_px
        assert img.shape[0] > 300 and img.shape[1] > 600 and img.std() > 10   # not blank
        if name != "path_map.png" and name != "covariance.png":
            for box in lay.axes:
                assert box.xlim[0] == pytest.approx(0.0) and box.xlim[1] == pytest.approx(run_s), (name, box.xlim)
    # events.png: the kidnap's dashed line stands at 3 s of a 15 s axis, in pixels of the written file
    ev = layouts["events.png"].axes[0]
    img = _rgb(out / "events.png")
    x_kid = int(round(ev.pixel(KIDNAP_S, 0.0)[0]))
    y0, y1 = int(ev.box_px[1]) + 3, int(ev.box_px[3]) - 3
    dark = lambda x: int(np.sum(img[y0:y1, x].max(axis=-1) < 80))  # noqa: E731
    assert max(dark(x) for x in range(x_kid - 1, x_kid + 2)) > 0.3 * (y1 - y0)
    x_off = int(round(ev.pixel(KIDNAP_S + 1.5, 0.0)[0]))
    assert dark(x_off) < 0.1 * (y1 - y0)


def test_path_map_has_the_occupancy_legend_and_the_contact_where_it_was(contact_run):
    out, summary, _ = contact_run
    lay = write_plots(out)["path_map.png"]
    img = _rgb(out / "path_map.png")
    main = lay.axes[0]
    contacts = summary["contacts"]
    assert len(lay.axes) == 1 + min(4, len(contacts))          # one zoom inset per contact
    c = contacts[0]
    assert _near(img, main.pixel(c["x_m"], c["y_m"]), 6, MAGENTA) >= 10
    # nowhere else near the route's start is there a contact marker
    start = np.asarray(load_scenario(out / "scenario.toml").route.checkpoints[0], float)
    if np.hypot(*(start - [c["x_m"], c["y_m"]])) > 20:
        assert _near(img, main.pixel(*start), 6, MAGENTA) == 0
    # the inset is centred on the contact
    inset = lay.axes[1]
    assert _near(img, inset.pixel(c["x_m"], c["y_m"]), 8, MAGENTA) >= 20
    # the legend of the map's colours sits right of the map: road grey and crosswalk white swatches
    x1 = int(main.box_px[2]) + 5
    legend = img[:, x1:]
    for code in (Code.ROAD, Code.OFF_ROAD):
        assert np.sum(np.all(legend == np.asarray(CODE_COLOURS_RGB[code]), axis=-1)) > 40, code


def test_animation_plays_at_its_stated_speed_and_flashes_the_contact(contact_run):
    import imageio.v2 as imageio

    out, summary, _ = contact_run
    n = summary["ticks"]
    speed, stride = playback(n, 0.1)
    assert speed == 1.0 and stride == 1                     # 15 s of run: shown in real time
    reader = imageio.get_reader(out / "animation.mp4")
    count = sum(1 for _ in reader)
    assert count == frame_count(n, 0.1) == n
    meta = reader.get_meta_data()
    assert meta["fps"] == pytest.approx(10.0)
    assert count / meta["fps"] == pytest.approx(n * 0.1 / speed, abs=0.11)  # video length = run / speed
    # the contact flashes at its place in the overview, and is not there before it happened
    c = summary["contacts"][0]
    run = _load_animation_run(out)
    lay = _lay_out(run)
    px = ((c["x_m"] - lay.view_extent[0]) * lay.overview_px_per_m, (lay.view_extent[3] - c["y_m"]) * lay.overview_px_per_m)
    during = animation_frame(out, c["time_s"] + 0.2)
    before = animation_frame(out, max(0.0, c["time_s"] - 1.0))
    assert during.shape == (lay.frame_h_px, lay.frame_w_px, 3)
    ring = lambda img: sum(_near(img, (px[0] + dx, px[1] + dy), 3, MAGENTA, tol=30)  # noqa: E731
                           for dx, dy in ((14, 0), (-14, 0), (0, 14), (0, -14), (20, 0), (-20, 0), (0, 20), (0, -20)))
    assert ring(during) > 0 and ring(before) == 0
    # every driven position lies inside the overview (the whole route is shown)
    assert np.all((lay.trail_px >= 0) & (lay.trail_px < [lay.overview_w_px, lay.overview_h_px]))
    # the legend column: the road's grey swatch is there
    legend = during[:, -200:]
    assert np.sum(np.all(legend == np.asarray(CODE_COLOURS_RGB[Code.ROAD]), axis=-1)) > 40


def test_report_md_lists_the_contact_and_accounts_for_the_time(contact_run):
    out, summary, res = contact_run
    text = (out / "report.md").read_text()
    c = summary["contacts"][0]
    assert "road edge" in text and f"{c['x_m']:.1f}" in text and f"{c['time_s']:.1f}" in text
    o = res.outcome
    assert sum(r.share for r in o.reasons) == pytest.approx(1.0)
    assert sum(r.seconds for r in o.reasons) == pytest.approx(summary["ticks"] * 0.1)
    assert sum(r.lost_s for r in o.reasons) + o.distance_difference_s == pytest.approx(o.driven_s - o.predicted_s)
    assert o.energy_Wh_per_km == pytest.approx(summary["energy_used_J"] / 3.6 / summary["distance_driven_m"])
