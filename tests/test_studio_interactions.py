"""The studio's editors and live controls in a real browser (headless Debian Chromium, Playwright, real pointer
events and keys).

One studio server and one browser for the module. The map editor: a scale from two points with lat/lon,
Geoman's vertex drag and delete of a polygon, and undo. The scenario editor on the shipped track map: a
checkpoint's heading arrow dragged, a scripted pedestrian, a kidnap, a GPS-breakup zone and a wet-road spell
placed; the saved TOML is read back with cosim.scenario.load_scenario. The live view: Pause, Step (one tick
each), Real time and Fast on a run the studio started; attaching to a run started as `cosim run --live`, and
that run's replay showing the light colours its traffic.npz kept.
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
import time

import cv2
import numpy as np
import pytest

from studio_helpers import (CHROMIUM, CHROMIUM_ARGS, PROJECT_ROOT, StudioServer, click_px, draw_polygon,
                            require_browser, screenshot, wait_page)

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def studio(tmp_path_factory):
    require_browser()
    root = tmp_path_factory.mktemp("studio") / "root"
    for d in ("maps", "scenarios", "runs", "sumo_nets"):
        (root / d).mkdir(parents=True)
    shutil.copytree(PROJECT_ROOT / "maps/track", root / "maps/track")
    shutil.copytree(PROJECT_ROOT / "sumo_nets/track", root / "sumo_nets/track")
    shutil.copy(PROJECT_ROOT / "scenarios/track_basic.toml", root / "scenarios/track_basic.toml")
    server = StudioServer(root)
    yield server
    server.stop()


@pytest.fixture(scope="module")
def browser_ctx(tmp_path_factory, studio):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        ctx = pw.chromium.launch_persistent_context(str(tmp_path_factory.mktemp("profile")), executable_path=CHROMIUM,
                                                    headless=True, args=CHROMIUM_ARGS,
                                                    viewport={"width": 1400, "height": 860}, bypass_csp=True)
        yield ctx
        ctx.close()


@pytest.fixture()
def page(browser_ctx, studio):
    pg = browser_ctx.new_page()
    errors: list[str] = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.goto(studio.url)
    pg.wait_for_function("window.studio && window.studio.info")
    yield pg
    pg.close()
    assert not errors, f"the page raised: {errors}"


def _wait(page, js: str, timeout: float = 10000) -> None:
    wait_page(page, js, timeout, ("#status", "#toasts", "#scenario-errors", "#scale-now", "#run-status"))


def _load_replay(page, run: str) -> None:
    """The replay tab showing the run folder ``run`` (e.g. runs/NAME) alone."""
    page.click("#tab-replay")
    _wait(page, f"[...document.querySelectorAll('#replay-a option')].some((o) => o.value === '{run}')")
    page.select_option("#replay-a", run)
    page.select_option("#replay-b", "")
    page.click("#replay-load")
    _wait(page, f"document.getElementById('replay-info').textContent.includes('{run.split('/')[-1]}')")


def _replay_to_end(page) -> None:
    page.focus("#replay-slider")
    page.keyboard.press("End")
    _wait(page, "+document.getElementById('replay-slider').value === +document.getElementById('replay-slider').max")


def _at_px(page, c: float, r: float) -> tuple[float, float]:
    return tuple(page.evaluate("([c, r]) => window.studio.pxToPage(c, r)", [c, r]))


def _at_world(page, x: float, y: float) -> tuple[float, float]:
    return tuple(page.evaluate("([x, y]) => window.studio.worldToPage(x, y)", [x, y]))


def _click_at(page, at: tuple[float, float]) -> None:
    page.mouse.move(*at, steps=3)
    page.mouse.click(*at)


def _click_world(page, x: float, y: float) -> None:
    _click_at(page, _at_world(page, x, y))


def _drag(page, frm: tuple[float, float], to: tuple[float, float]) -> None:
    page.mouse.move(*frm, steps=3)
    page.mouse.down()
    page.mouse.move(*to, steps=12)
    page.mouse.up()
    page.wait_for_timeout(200)


def _polygons(page, cls: str) -> list:
    return [p["polygon"] for p in page.evaluate("window.studio.editor.currentDrawing()").get(cls, [])]


def test_map_scale_two_points_latlon_edit_delete_undo(page, tmp_path):
    img = np.full((200, 300, 3), 238, np.uint8)
    cv2.imwrite(str(tmp_path / "sketch.png"), img)
    page.fill("#new-name", "geo_map")
    page.set_input_files("#new-image", str(tmp_path / "sketch.png"))
    page.wait_for_selector("#map .leaflet-image-layer")

    # two points 200 px apart, 0.0004 deg of longitude apart on the equator: 44.48 m, 0.2224 m per pixel
    for sel, v in (("#lat1", "0"), ("#lon1", "0"), ("#lat2", "0"), ("#lon2", "0.0004")):
        page.fill(sel, v)
    page.click("#scale-geo")
    click_px(page, 50, 100)
    click_px(page, 250, 100)
    _wait(page, "document.getElementById('scale-now').textContent.startsWith('two points')")
    scale = page.evaluate("window.studio.editor.currentDrawing().scale")
    assert [p["px"] for p in scale["two_points"]] == [[50, 100], [250, 100]]
    assert [(p["lat_deg"], p["lon_deg"]) for p in scale["two_points"]] == [(0, 0), (0, 0.0004)]
    expected_mpp = 6371000 * math.radians(0.0004) / 200
    assert page.evaluate("window.studio.current.frame.r") == pytest.approx(expected_mpp, rel=0.01)

    # a road, then Geoman's edit: its (290, 80) vertex dragged to (280, 60)
    corners = [(10, 80), (290, 80), (290, 120), (10, 120)]
    draw_polygon(page, "roads", corners)
    drawn = np.array(_polygons(page, "roads")[0])
    assert np.abs(drawn - corners).max() < 1.5
    page.click("#edit")
    page.wait_for_selector(".marker-icon")
    _drag(page, _at_px(page, 290, 80), _at_px(page, 280, 60))
    page.click("#edit")  # edit mode off
    _wait(page, "window.studio.editor.currentDrawing().roads[0].polygon"
                ".some(([c, r]) => Math.abs(c - 280) < 1.5 && Math.abs(r - 60) < 1.5)")
    edited = np.array(_polygons(page, "roads")[0])
    moved = np.argmin(np.abs(edited - [280, 60]).sum(axis=1))
    assert np.abs(edited[moved] - [280, 60]).max() < 1.5, edited
    assert np.abs(np.delete(edited, moved, 0) - [c for c in corners if c != (290, 80)]).max() < 1.5

    # Geoman's delete: a click on the road removes it; undo brings back the edited road
    page.click("#delete")
    click_px(page, 150, 100)
    page.click("#delete")  # removal mode off
    _wait(page, "!(window.studio.editor.currentDrawing().roads || []).length")
    page.click("#undo")
    _wait(page, "(window.studio.editor.currentDrawing().roads || []).length === 1")
    assert np.abs(np.array(_polygons(page, "roads")[0]) - edited).max() < 0.01
    page.click("#undo")  # and once more: the vertex back where it was drawn
    _wait(page, "Math.abs(window.studio.editor.currentDrawing().roads[0].polygon[1][1] - 80) < 1.5")
    assert np.abs(np.array(_polygons(page, "roads")[0]) - drawn).max() < 0.01


def _marker_at(page, title: str) -> tuple[float, float]:
    box = page.locator(f"#map .leaflet-marker-icon[title='{title}']").bounding_box()
    return box["x"] + box["width"] / 2, box["y"] + box["height"] / 2


def test_map_holes_and_junction_hints_saved_and_imported(page, studio, tmp_path):
    from cosim.world.drawn import load_drawing
    from cosim.world.grid import OccupancyGrid

    cv2.imwrite(str(tmp_path / "ring.png"), np.full((200, 300, 3), 238, np.uint8))
    page.fill("#new-name", "ring_map")
    page.set_input_files("#new-image", str(tmp_path / "ring.png"))
    page.wait_for_selector("#map .leaflet-image-layer")
    page.fill("#mpp", "0.2")
    page.click("#scale-apply")
    _wait(page, "document.getElementById('scale-now').textContent.startsWith('0.2 m per pixel')")

    # a road block 56 m x 24 m with an island (a hole) 24 m x 8 m: a one-lane ring round it
    outer = [(10, 40), (290, 40), (290, 160), (10, 160)]
    draw_polygon(page, "roads", outer)
    island = [(90, 80), (210, 80), (210, 120), (90, 120)]
    page.click("#draw-hole")
    for c, r in island + island[:1]:
        click_px(page, c, r)
    _wait(page, "(window.studio.editor.currentDrawing().roads[0].holes || []).length === 1")
    # a second hole, deleted again by a click inside it
    page.click("#draw-hole")
    for c, r in [(240, 90), (270, 90), (270, 110), (240, 110), (240, 90)]:
        click_px(page, c, r)
    _wait(page, "(window.studio.editor.currentDrawing().roads[0].holes || []).length === 2")
    page.click("#delete-hole")
    click_px(page, 255, 100)
    _wait(page, "window.studio.editor.currentDrawing().roads[0].holes.length === 1")
    # a hole outside every road is refused
    page.click("#draw-hole")
    for c, r in [(20, 5), (40, 5), (40, 20), (20, 20), (20, 5)]:
        click_px(page, c, r)
    _wait(page, "document.getElementById('toasts').textContent.includes('a hole must lie inside one road polygon')")
    assert len(page.evaluate("window.studio.editor.currentDrawing().roads[0].holes")) == 1

    # junction hints: one named, one numbered (then dragged), one placed and deleted
    page.fill("#junction-id", "J_west")
    page.click("#add-junction")
    click_px(page, 50, 100)
    page.click("#add-junction")
    click_px(page, 150, 60)
    page.click("#add-junction")
    click_px(page, 150, 140)
    _wait(page, "(window.studio.editor.currentDrawing().junctions || []).length === 3")
    assert [j["id"] for j in page.evaluate("window.studio.editor.currentDrawing().junctions")] == ["J_west", "J_1", "J_2"]
    _drag(page, _marker_at(page, "junction J_1"), _at_px(page, 250, 100))
    _wait(page, "window.studio.editor.currentDrawing().junctions.some((j) => j.id === 'J_1' && Math.abs(j.px[0] - 250) < 1.5)")
    page.click("#delete-junction")
    _click_at(page, _marker_at(page, "junction J_2"))
    _wait(page, "window.studio.editor.currentDrawing().junctions.length === 2")

    page.click("#map-save")
    _wait(page, "document.getElementById('lint').textContent.includes('lane coverage')", timeout=120000)
    # drawing.json as `cosim import drawing` reads it: the hole and the hints, in pixels
    drawing = load_drawing(studio.root / "maps/ring_map")
    (road,) = drawing.roads
    assert np.abs(road.points_px - outer).max() < 1.5
    (hole,) = road.holes_px
    assert np.abs(hole - island).max() < 1.5
    hints = {j["id"]: j["px"] for j in drawing.junctions}
    assert set(hints) == {"J_west", "J_1"}
    assert np.abs(np.array(hints["J_west"]) - (50, 100)).max() < 1.5
    assert np.abs(np.array(hints["J_1"]) - (250, 100)).max() < 1.5
    # the import cut the island out of the grid: off-road inside, road on the ring
    grid = OccupancyGrid.load(studio.root / "maps/ring_map")
    assert grid.codes[100, 150] == 0 and grid.codes[60, 150] == 1 and grid.codes[100, 50] == 1
    # and the map opened again (as Save does) keeps both: what a loaded drawing has, the editor keeps
    _wait(page, "window.studio.editor.currentDrawing().roads[0].holes && "
                "window.studio.editor.currentDrawing().junctions.length === 2")
    again = page.evaluate("window.studio.editor.currentDrawing()")
    assert np.abs(np.array(again["roads"][0]["holes"][0]) - hole).max() < 0.01
    assert {j["id"]: j["px"] for j in again["junctions"]} == hints
    screenshot(page, tmp_path, "studio_map_holes_junctions")


def _open_track(page, shots=None) -> None:
    page.select_option("#map-list", label="track (net) (drawing)")
    page.click("#map-open")
    _wait(page, "window.studio.current && window.studio.current.name === 'track' && window.studio.scenario.mapRef")
    if shots is not None:  # the map editor on the track: its polygons, its net's lanes, its junction hints
        page.wait_for_selector("#map .junction-hint")
        screenshot(page, shots, "studio_map_track")
    page.click("#tab-scenario")


def test_scenario_heading_arrow_and_events_saved(page, studio, tmp_path):
    from cosim.scenario import load_scenario

    _open_track(page, tmp_path)
    page.fill("#scenario-name", "pw_events")
    for n, xy in enumerate(((16.7, 60.0), (100.0, 236.7)), start=1):  # on lanes (the first: northbound)
        _click_world(page, *xy)
        _wait(page, f"window.studio.scenario.route.checkpoints.length === {n}")
    route = page.evaluate("window.studio.scenario.route")
    assert route["start_heading_deg"] == pytest.approx(90, abs=3)  # snapped: north along the west straight
    start = route["checkpoints"][0]

    # the start arrow's handle (the first arrow drawn) dragged to 30 deg from the start checkpoint
    handle = page.locator(".arrow-handle").first.bounding_box()
    grab = (handle["x"] + handle["width"] / 2, handle["y"] + handle["height"] / 2)
    aim = math.radians(30)
    _drag(page, grab, _at_world(page, start[0] + 20 * math.cos(aim), start[1] + 20 * math.sin(aim)))
    _wait(page, "Math.abs(window.studio.scenario.route.start_heading_deg - 30) < 2")

    # a scripted pedestrian, a kidnap, a GPS-breakup zone drawn with Geoman, a wet-road spell
    page.check("input[name=tool][value=pedestrian]")
    _click_world(page, 20.0, 120.0)
    _wait(page, "window.studio.scenario.events.pedestrians.length === 1")
    page.check("input[name=tool][value=kidnap]")
    _click_world(page, 15.0, 160.0)
    _wait(page, "window.studio.scenario.events.kidnap.length === 1")
    page.check("input[name=tool][value=breakup]")
    corners = [(5.0, 90.0), (25.0, 90.0), (25.0, 110.0), (5.0, 110.0)]
    for xy in corners + corners[:1]:
        _click_world(page, *xy)
    _wait(page, "window.studio.scenario.events.gps_breakup_zones.length === 1")
    page.check("input[name=tool][value=checkpoint]")
    page.click("#add-wet")
    for key, value in (("start_time_s", "5"), ("end_time_s", "40"), ("mu", "0.35")):
        field = page.locator(f"input.ev[data-list=wet_road][data-key={key}]")
        field.fill(value)
        field.press("Tab")
    field = page.locator("input.ev[data-list=pedestrians][data-key=start_time_s]")
    field.fill("12")
    field.press("Tab")
    _wait(page, "window.studio.scenario.events.wet_road[0].mu === 0.35 && "
                "window.studio.scenario.events.pedestrians[0].start_time_s === 12")

    page.click("#scenario-save")
    _wait(page, "document.getElementById('status').textContent.includes('saved scenarios/pw_events.toml')")
    sc = load_scenario(studio.root / "scenarios/pw_events.toml")
    assert sc.route.start_heading_deg == pytest.approx(30, abs=2)
    assert np.allclose(sc.route.checkpoints[0], start)
    (ped,) = sc.events.pedestrians
    assert np.allclose(ped.start, (20, 120), atol=0.3) and ped.start_time_s == 12 and ped.heading_deg == 180
    (kid,) = sc.events.kidnap
    assert np.allclose(kid.to, (15, 160), atol=0.3) and kid.time_s == 20
    (zone,) = sc.events.gps_breakup_zones
    assert np.abs(np.array(zone, float) - corners).max() < 0.3
    (wet,) = sc.events.wet_road
    assert (wet.start_time_s, wet.end_time_s, wet.mu) == (5, 40, 0.35)


def _tick(page) -> int:
    """The tick the live view shows last ("RUN: t 1.2 s, tick 12")."""
    text = page.inner_text("#run-status")
    assert ", tick " in text, text
    return int(text.rsplit(", tick ", 1)[1].split()[0])


def _shows_tick(n: int) -> str:
    """JS: the live view shows tick n (exactly: not 12 for 1)."""
    return ("(() => { const m = /, tick (\\d+)/.exec(document.getElementById('run-status').textContent); "
            f"return m !== null && Number(m[1]) === {n}; }})()")


def _pace_answered(page, pace: str, timeout: float = 60000) -> int:
    """The run's answer to the pace asked ("paused at tick 12": the loop holds at 12): its tick."""
    _wait(page, f"document.getElementById('run-pace').textContent.startsWith('{pace} at tick ')", timeout=timeout)
    return int(page.inner_text("#run-pace").rsplit(" ", 1)[1])


def _paused_at(page) -> int:
    """Pause clicked: the run says the tick it holds at, and the page shows that tick's frame."""
    page.click("#ctl-pause")
    n = _pace_answered(page, "paused")
    _wait(page, _shows_tick(n), timeout=30000)
    return n


def _step_to(page, n: int, keyboard: bool = False) -> None:
    """One Step (a click, or Enter on the focused button): the run holds again at tick n, and shows it."""
    if keyboard:
        page.focus("#ctl-step")
        page.keyboard.press("Enter")
    else:
        page.click("#ctl-step")
    # the run answers at the next tick it holds at: n if Step advanced exactly one tick (else the wait fails)
    assert _pace_answered(page, "paused") == n, "Step did not advance exactly one tick"
    _wait(page, _shows_tick(n), timeout=30000)


def _rate_received(page, first: int, last: int) -> float:
    """Ticks per second of wall time between the page receiving tick `first` and tick `last` (page clock)."""
    return page.evaluate("""([first, last]) => {
        const a = window.studio.live.arrivals, s = a.find(([t]) => t >= first), e = a.find(([t]) => t >= last);
        return (e[0] - s[0]) / ((e[1] - s[1]) / 1000); }""", [first, last])


#: ticks (6 s at dt 0.1 s) over which real time is measured: long enough for a loaded machine's jitter
REALTIME_WINDOW_TICKS = 60


def test_live_pause_step_realtime_fast(page, studio, tmp_path):
    page.click("#tab-run")
    page.select_option("#run-scenario", "scenarios/track_basic.toml")
    page.click("#ctl-pause")  # asked of the run as it is attached to: it holds within its first ticks
    page.click("#run-start")
    _wait(page, "document.getElementById('run-status').textContent.includes(', tick ')", timeout=120000)
    n = _paused_at(page)
    _step_to(page, n + 1)
    _step_to(page, n + 2, keyboard=True)

    # Real time: the loop at the wall clock's pace, 10 ticks/s (dt 0.1 s), as the page received the frames
    page.click("#ctl-realtime")
    n_rt = _pace_answered(page, "real time")
    first, last = n_rt + 5, n_rt + 5 + REALTIME_WINDOW_TICKS
    _wait(page, f"window.studio.live.arrivals.some(([t]) => t >= {last})", timeout=120000)
    realtime = _rate_received(page, first, last)
    # paced, the loop cannot run ahead of 10/s; a loaded machine may lag it, not by half
    assert 5 < realtime < 13, f"{realtime:.1f} ticks per s in real time (dt 0.1 s: 10)"
    screenshot(page, tmp_path, "studio_live_track")

    # Fast: the rest of the run (to the goal, ~70 s of simulated time) at the loop's own pace
    page.click("#ctl-fast")
    n_fast = _pace_answered(page, "fast")
    _wait(page, "document.getElementById('run-status').textContent.includes('goal reached at t ')", timeout=180000)
    goal_tick = page.evaluate("window.studio.live.arrivals[window.studio.live.arrivals.length - 1][0]")
    assert goal_tick > n_fast + 100, (n_fast, goal_tick)
    fast = _rate_received(page, n_fast, goal_tick)
    assert fast > 2 * realtime, f"Fast: {fast:.1f} ticks per s, real time {realtime:.1f}"
    print(f"live pacing: real time {realtime:.1f} ticks/s, fast {fast:.1f} ticks/s")


def test_attach_to_a_terminal_run_and_replay_its_lights(page, studio, tmp_path):
    out = studio.root / "runs/terminal_run"
    log = open(studio.root / "terminal_run.log", "w")
    proc = subprocess.Popen([sys.executable, "-m", "cosim.cli", "run", str(studio.root / "scenarios/track_basic.toml"),
                             "--live", "--live-wait", "60", "--out", str(out), "--no-plots", "--no-progress"],
                            stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, cwd=PROJECT_ROOT,
                            env={**os.environ, "PYTHONPATH": str(PROJECT_ROOT)})
    try:
        end = time.monotonic() + 90
        while time.monotonic() < end and not (out / "live.json").is_file():
            assert proc.poll() is None, (studio.root / "terminal_run.log").read_text()
            time.sleep(0.2)
        assert (out / "live.json").is_file() and (out / "bus.secret").is_file()
        page.click("#tab-run")
        _wait(page, "[...document.querySelectorAll('#live-list option')].some((o) => o.value === 'runs/terminal_run')")
        page.select_option("#live-list", "runs/terminal_run")
        page.click("#ctl-pause")
        page.click("#run-attach")
        _wait(page, "document.getElementById('run-status').textContent.includes(', tick ')", timeout=30000)
        n = _paused_at(page)  # the viewer's requests reach the terminal's run too
        _step_to(page, n + 1)
        assert proc.poll() is None
        page.click("#ctl-fast")  # to the end: the terminal's run keeps its traffic and lights (traffic.npz)
        assert proc.wait(90) == 0, (studio.root / "terminal_run.log").read_text()
    finally:
        if proc.poll() is None:
            proc.terminate()
            proc.wait(15)
        log.close()

    # its replay shows the light colours SUMO showed, tick by tick
    from cosim.report.run_files import read_light_states

    lights = read_light_states(out)
    assert lights, "the run kept no light states"
    ticks = sorted(lights)
    _load_replay(page, "runs/terminal_run")
    colours = {"r": "#ff2020", "y": "#ffd000", "g": "#20d040"}

    def shown() -> list[str]:
        return page.evaluate("""[...document.querySelectorAll('#map path.light-lamp')].map((p) => p.getAttribute('fill'))
                                .filter((f) => ['#ff2020', '#ffd000', '#20d040'].includes(f))""")

    assert sorted(shown()) == sorted(colours[c] for c in lights[ticks[0]].values())
    _replay_to_end(page)
    assert sorted(shown()) == sorted(colours[c] for c in lights[ticks[-1]].values())
    reds = [t for t in ticks if "r" in lights[t].values()]
    assert reds, "no red light in the run"
    screenshot(page, tmp_path, "studio_replay_lights")


def test_studio_run_replay_shows_traffic_and_lights(page, studio, tmp_path):
    """A run the studio starts runs without the animation but keeps its traffic frames: its replay draws the
    other vehicles, the persons and the lights' colours (as traffic.npz kept them)."""
    from cosim.report.run_files import read_light_states, read_traffic

    text = (studio.root / "scenarios/track_basic.toml").read_text()
    for old, new in (('name = "track_basic"', 'name = "track_traffic"'), ("end_time_s = 300.0", "end_time_s = 40.0"),
                     ("vehicles_per_hour = 0.0", "vehicles_per_hour = 1440.0"),
                     ("persons_per_hour = 0.0", "persons_per_hour = 720.0")):
        assert old in text, old
        text = text.replace(old, new)
    (studio.root / "scenarios/track_traffic.toml").write_text(text)
    page.click("#tab-run")
    _wait(page, "[...document.querySelectorAll('#run-scenario option')].some((o) => o.value === 'scenarios/track_traffic.toml')")
    page.select_option("#run-scenario", "scenarios/track_traffic.toml")
    page.click("#ctl-fast")
    page.click("#run-start")
    _wait(page, "document.getElementById('run-status').textContent.includes('ended')", timeout=240000)
    run = page.inner_text("#run-status").split(":", 1)[0]
    out = studio.root / run
    end = time.monotonic() + 60  # the run's process writes its last files as it exits
    while time.monotonic() < end and not ((out / "summary.json").is_file() and (out / "traffic.npz").is_file()):
        time.sleep(0.2)
    assert (out / "traffic.npz").is_file(), sorted(p.name for p in out.iterdir())
    assert not (out / "animation.mp4").exists() and not (out / "animation.gif").exists()
    traffic, lights = read_traffic(out), read_light_states(out)
    last = max(traffic)
    vehicles, persons = traffic[last]
    assert len(vehicles) > 0 and len(persons) > 0, (len(vehicles), len(persons))

    _load_replay(page, run)
    _replay_to_end(page)

    def fills(selector: str) -> list[str]:
        return page.evaluate(f"[...document.querySelectorAll('{selector}')].map((p) => p.getAttribute('fill'))")

    shown = fills("#map .leaflet-run-pane path")
    assert shown.count("#404040") == len(vehicles), (shown, len(vehicles))
    assert shown.count("#ff8000") == len(persons), (shown, len(persons))
    colours = {"r": "#ff2020", "y": "#ffd000", "g": "#20d040"}
    assert sorted(fills("#map path.light-lamp")) == sorted(colours[c] for c in lights[last].values())
    assert sorted(fills("#map path.light-zone")) == sorted(colours[c] for c in lights[last].values())
    screenshot(page, tmp_path, "studio_replay_traffic")
