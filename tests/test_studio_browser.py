"""cosim studio in a real browser: headless Debian Chromium driven by Playwright with real pointer events.

One end-to-end flow: a new map from an image, its scale from two clicked points, a road and a crosswalk
drawn vertex by vertex, a mark outside the road flagged and undone, Save (which imports it), two checkpoints
clicked (snapped to the new net's lanes), a form field's validation error, Plan, Save, Run, and the live view
followed until the car reaches the goal. The files written are checked; screenshots go to the test's folder
(COSIM_STUDIO_SHOTS=DIR keeps them there too).
"""

from __future__ import annotations

import json
import tomllib
import warnings
from importlib.metadata import version
from pathlib import Path

import cv2
import numpy as np
import pytest

from studio_helpers import (CHROMIUM, CHROMIUM_ARGS, StudioServer, click_px, draw_polygon, require_browser,
                            screenshot, version_drift, wait_page)

pytestmark = pytest.mark.slow

W, H = 300, 200


def _image(path: Path) -> None:
    """A plain sketch: light grey paper with a darker band where the road will be drawn."""
    img = np.full((H, W, 3), 238, np.uint8)
    img[80:121, 10:291] = (200, 200, 200)
    cv2.imwrite(str(path), img)


@pytest.fixture()
def studio(tmp_path):
    require_browser()
    root = tmp_path / "root"
    for d in ("maps", "scenarios", "runs", "sumo_nets"):
        (root / d).mkdir(parents=True)
    server = StudioServer(root)
    yield server
    server.stop()


@pytest.fixture()
def page(tmp_path, studio):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        ctx = pw.chromium.launch_persistent_context(str(tmp_path / "profile"), executable_path=CHROMIUM,
                                                    headless=True, args=CHROMIUM_ARGS,
                                                    viewport={"width": 1400, "height": 860},
                                                    bypass_csp=True)  # the page forbids eval: the waits evaluate
        drift = version_drift(version("playwright"), ctx.browser.version if ctx.browser else "unknown")
        if drift:
            warnings.warn(drift)
            print(drift)
        pg = ctx.new_page()
        errors: list[str] = []
        pg.on("pageerror", lambda e: errors.append(str(e)))
        yield pg
        ctx.close()
        assert not errors, f"the page raised: {errors}"


def _wait(page, js: str, timeout: float = 30000) -> None:
    wait_page(page, js, timeout, ("#status", "#toasts", "#scenario-errors", "#plan-table", "#run-status", "#lint",
                                  "#mark-flags"))


def _shot(page, tmp_path: Path, name: str) -> Path:
    return screenshot(page, tmp_path, name)


def test_draw_import_plan_run_live(studio, page, tmp_path):
    root = studio.root
    image = tmp_path / "sketch.png"
    _image(image)
    page.goto(studio.url)
    _wait(page, "window.studio && window.studio.info")

    # a new map from an image, scaled by two clicked points 200 px apart = 40 m
    page.fill("#new-name", "pw_map")
    page.set_input_files("#new-image", str(image))
    page.wait_for_selector("#map .leaflet-image-layer")
    page.fill("#scale-distance", "40")
    page.click("#scale-dist")
    click_px(page, 50, 100)
    click_px(page, 250, 100)
    _wait(page, "document.getElementById('scale-now').textContent.startsWith('0.2 m per pixel')")

    # a straight road 8 m wide, a crosswalk across it; a stop sign off the road is flagged, then undone
    draw_polygon(page, "roads", [(10, 80), (290, 80), (290, 120), (10, 120)])
    draw_polygon(page, "crosswalks", [(140, 78), (150, 78), (150, 122), (140, 122)])
    draw_polygon(page, "stop_signs", [(20, 20), (40, 20), (40, 40), (20, 40)])
    page.wait_for_selector(".mark-off-road")
    assert "stop_1 lies outside every road" in page.inner_text("#mark-flags")
    _shot(page, tmp_path, "studio_map_flagged")
    page.click("#undo")
    _wait(page, "!document.querySelector('.mark-off-road')")

    page.click("#map-save")
    _wait(page, "document.getElementById('lint').textContent.includes('lane coverage')", timeout=60000)
    lint = page.inner_text("#lint")
    assert "crossings: 1" in lint and "dead ends: 0" in lint
    page.wait_for_selector("#map path.leaflet-interactive")
    _shot(page, tmp_path, "studio_map_saved")

    drawing = json.loads((root / "maps/pw_map/drawing.json").read_text())
    assert drawing["scale"] == {"metres_per_pixel": 0.2}
    assert [p["id"] for p in drawing["roads"]] == ["road_1"] and [p["id"] for p in drawing["crosswalks"]] == ["cw_1"]
    assert not drawing.get("stop_signs")
    road = np.array(drawing["roads"][0]["polygon"], float)
    assert road.shape == (4, 2) and np.abs(road - [[10, 80], [290, 80], [290, 120], [10, 120]]).max() < 1.5
    assert (root / "maps/pw_map/grid.json").is_file() and (root / "sumo_nets/pw_map/pw_map.net.xml").is_file()

    # the scenario: two checkpoints clicked near the road's ends (snapped onto the eastbound lane)
    page.click("#tab-scenario")
    page.fill("#scenario-name", "pw_route")
    for n, (c, r) in enumerate(((30, 106), (262, 106)), start=1):
        click_px(page, c, r)
        _wait(page, f"window.studio.scenario.route.checkpoints.length === {n}")
    cps = page.evaluate("window.studio.scenario.route.checkpoints")
    assert cps[0][0] < 10 < 45 < cps[1][0], cps  # start at the west end, goal at the east end
    # world y of row 106 is (199 - 106) * 0.2 = 18.6 m; the lane centre lies a lane's half width off the axis
    assert all(abs(cp[1] - 18.6) > 0.05 for cp in cps), cps

    # a bad value shows the CLI's own validation text beside its field
    page.click("summary:has-text('vehicle')")
    field = page.locator("[data-field='vehicle.max_speed_kmh']")
    field.fill("-3")
    field.press("Tab")
    _wait(page, "document.querySelector(\"[data-error='vehicle.max_speed_kmh']\").textContent.length > 0")
    assert "greater than 0" in page.inner_text("[data-error='vehicle.max_speed_kmh']")
    assert "invalid scenario" in page.inner_text("#scenario-errors")
    field.fill("")
    field.press("Tab")
    _wait(page, "document.getElementById('scenario-errors').textContent === ''")

    page.click("#plan")
    _wait(page, "document.getElementById('plan-table').textContent.includes('distance')", timeout=60000)
    assert "lanes mode" in page.inner_text("#plan-table")
    _shot(page, tmp_path, "studio_plan")
    page.click("#scenario-save")
    _wait(page, "document.getElementById('status').textContent.includes('saved scenarios/pw_route.toml')")
    sc = tomllib.loads((root / "scenarios/pw_route.toml").read_text())
    assert sc["name"] == "pw_route" and len(sc["route"]["checkpoints"]) == 2 and sc["map"] == "../maps/pw_map"

    # run it and watch it live until the goal
    page.click("#tab-run")
    page.select_option("#run-scenario", "scenarios/pw_route.toml")
    page.click("#run-start")
    _wait(page, "document.getElementById('run-status').textContent.includes('live') || "
                           "document.getElementById('run-status').textContent.includes('t ')", timeout=90000)
    _wait(page, "document.getElementById('run-status').textContent.includes('goal reached')",
                           timeout=90000)
    _shot(page, tmp_path, "studio_live")
    events = page.inner_text("#events")
    assert "Crosswalk detected" in events
    runs = [d for d in (root / "runs").iterdir() if d.is_dir() and d.name.startswith("pw_route-studio-")]
    assert len(runs) == 1
    _wait(page, "document.getElementById('run-status').textContent.includes('ended')", timeout=60000)
    summary = json.loads((runs[0] / "summary.json").read_text())
    assert summary["reached_goal"] is True and summary["collisions"] == 0
    import time
    end = time.monotonic() + 20  # the run's process removes its live bus files as it exits
    while time.monotonic() < end and any((runs[0] / f).exists() for f in ("bus.secret", "live.json", "live_users")):
        time.sleep(0.1)
    assert not any((runs[0] / f).exists() for f in ("bus.secret", "live.json", "live_users"))

    # replay: the finished run, and beside it the same run (two folders side by side), scrubbed to the end
    page.click("#tab-replay")
    _wait(page, "document.querySelectorAll('#replay-a option').length > 0")
    run_rel = f"runs/{runs[0].name}"
    page.select_option("#replay-a", run_rel)
    page.select_option("#replay-b", run_rel)
    page.click("#replay-load")
    _wait(page, "document.getElementById('replay-info').textContent.includes('reached goal')")
    assert page.is_visible("#map-b")
    page.focus("#replay-slider")
    page.keyboard.press("End")
    last_t = summary["sim_time_s"]
    _wait(page, f"document.getElementById('replay-info').textContent.includes('t {last_t - 0.1:.1f} s')")
    assert page.inner_text("#replay-info").count(f"t {last_t - 0.1:.1f} s") == 2
    _shot(page, tmp_path, "studio_replay")
