"""An animation of a run, after it (OpenCV frames, imageio): the seed's display with the map, the path, the car
and its sensor footprints, a zoom on the car, a labelled speed gauge, event labels and the legends.

Played at one stated, constant speed (``PLAYBACK_SPEEDS``: the slowest that keeps the video within
``MAX_VIDEO_S``), written on every frame ("8x"): frame k shows tick k * stride, stride = speed / (FPS * dt).
Other vehicles are drawn as their footprints, persons as discs of a person's size, lights in the colour SUMO
showed at that tick, contacts flash where they happened. The overview always holds the whole route (the
driven and every planned path, the checkpoints) and has a scale bar. Reads only the run folder and the map.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cosim.report.legend import codes_in, draw_occupancy_legend
from cosim.report.map_render import colour_lut, nice_length_m
from cosim.report.outcome import flag_words, reason_words
from cosim.report.run_files import load_run, read_light_states, read_traffic
from cosim.report.run_view import light_rgb, light_zone_centres, map_crop
from cosim.report.runlog import FLAG_COLUMNS
from cosim.scenario import Scenario
from cosim.world.codes import CODE_COLOURS_RGB, Code
from cosim.world.grid import OccupancyGrid

FPS = 10
#: playback speeds offered (x real time); the slowest whose video lasts at most MAX_VIDEO_S is taken
PLAYBACK_SPEEDS = (1, 2, 4, 8, 16, 32, 64, 128, 256)
MAX_VIDEO_S = 40.0
#: kept for callers that bound the work: a run never gives more frames than this at the fastest speed
MAX_FRAMES = int(MAX_VIDEO_S * FPS)
ZOOM_HALF_M = 10.0
#: a person's footprint (disc radius, m); a contact flashes this long (s of the run) from its start
PERSON_RADIUS_M = 0.4
CONTACT_FLASH_S = 3.0

EGO_RGB = (255, 60, 60)
OTHER_VEHICLE_RGB = (235, 235, 235)
PERSON_RGB = tuple(CODE_COLOURS_RGB[Code.PERSON])
PATH_RGB = (255, 215, 0)
TRAIL_RGB = (255, 60, 60)
CONTACT_RGB = (255, 0, 255)
CAMERA_RGB = (0, 200, 0)
LIDAR_RGB = (255, 128, 0)
ESTIMATE_RGB = (124, 252, 0)


def playback(n_ticks: int, dt_s: float) -> tuple[float, int]:
    """(speed x real time, ticks per frame) for a run of ``n_ticks`` of ``dt_s``: the slowest offered speed
    whose video lasts at most MAX_VIDEO_S; the stride is speed / (FPS * dt), at least 1 tick."""
    sim_s = n_ticks * dt_s
    for speed in PLAYBACK_SPEEDS:
        stride = max(1, int(round(speed / (FPS * dt_s))))
        if sim_s / (stride * FPS * dt_s) <= MAX_VIDEO_S:
            break
    return stride * FPS * dt_s, stride


def frame_count(n_ticks: int, dt_s: float) -> int:
    """How many frames the animation of a run of ``n_ticks`` has (the last tick always gets one)."""
    _, stride = playback(n_ticks, dt_s)
    return len(range(0, n_ticks, stride)) + (0 if (n_ticks - 1) % stride == 0 else 1)


def _car_polygon(x, y, th, v) -> np.ndarray:
    pts = np.array([[-v.rear_overhang_m, -v.width_m / 2], [v.front_offset_m, -v.width_m / 2],
                    [v.front_offset_m, v.width_m / 2], [-v.rear_overhang_m, v.width_m / 2]])
    return _to_world(pts, x, y, th)


def _to_world(pts, x, y, th) -> np.ndarray:
    c, s = math.cos(th), math.sin(th)
    return np.stack([x + c * pts[:, 0] - s * pts[:, 1], y + s * pts[:, 0] + c * pts[:, 1]], -1)


def _footprints(sc) -> tuple[np.ndarray, np.ndarray]:
    v, cam, lid = sc.vehicle, sc.sensors.camera, sc.sensors.lidar
    f = v.front_offset_m
    camera = np.array([[f, -cam.width_m / 2], [f + cam.range_m, -cam.width_m / 2], [f + cam.range_m, cam.width_m / 2],
                       [f, cam.width_m / 2]])
    lidar = np.array([[f + lid.min_range_m, -lid.near_width_m / 2], [f + lid.range_m, -lid.far_width_m / 2],
                      [f + lid.range_m, lid.far_width_m / 2], [f + lid.min_range_m, lid.near_width_m / 2]])
    return camera, lidar


#: animation layout: the panel right of the overview, the zoom square in it, the legend column, the overview
PANEL_W_PX = 300
LEGEND_W_PX = 200
ZOOM_PX = 280
OVERVIEW_PX = 640.0
FRAME_MIN_H_PX = 720
#: the overview shows the run's area with this margin, each side at least this share of the other
VIEW_MARGIN_M = 15
VIEW_MIN_ASPECT = 0.6


@dataclass(frozen=True)
class _AnimationRun:
    """What the animation reads from a run folder."""

    scenario: Scenario
    grid: OccupancyGrid
    log: dict[str, np.ndarray]
    paths: list[tuple[int, np.ndarray]]
    traffic: dict[int, tuple[np.ndarray, np.ndarray]]  # tick -> (vehicle footprints, persons)
    map_rgb: np.ndarray | None = None                  # unused: windows are coloured as they are cut
    lights: dict[int, dict[int, str]] = field(default_factory=dict)  # tick -> {light zone: state}
    contacts: list[dict] = field(default_factory=list)
    dt_s: float = 0.1


@dataclass(frozen=True)
class _Layout:
    """Where things go in every frame: the overview (a crop of the map, scaled, paths drawn) on the left,
    the panel (zoom, gauge, labels) in the middle, the legends on the right."""

    overview: np.ndarray        # (height, width, 3), drawn on a copy each frame
    view_extent: tuple[float, float, float, float]  # world (x_left, x_right, y_bottom, y_top) of the overview
    overview_px_per_m: float
    frame_w_px: int
    frame_h_px: int
    zoom_px_per_m: float
    trail_px: np.ndarray        # the true positions of every log row in overview pixels
    camera_fp: np.ndarray       # sensor footprints in the car's frame (4, 2)
    lidar_fp: np.ndarray
    light_centres: dict[int, tuple[float, float]]
    legend: np.ndarray          # (frame_h, LEGEND_W_PX, 3), the same on every frame
    speed: float                # playback, x real time
    stride: int

    @property
    def overview_w_px(self) -> int:
        return self.overview.shape[1]

    @property
    def overview_h_px(self) -> int:
        return self.overview.shape[0]


@dataclass(frozen=True)
class _Frame:
    """One frame: its log row, the true pose there, the traffic at its tick, whether it ends the run."""

    row: int
    x_m: float
    y_m: float
    theta_rad: float
    others: np.ndarray          # other vehicles' footprints (V, 4, 2)
    persons: np.ndarray         # (P, 2)
    last: bool


def _load_animation_run(out_dir: Path) -> _AnimationRun:
    import json

    sc, grid, log, paths = load_run(out_dir)
    if len(log["tick"]) == 0:
        raise ValueError(f"{out_dir}/log.csv has no rows: nothing to animate")
    summary_file = out_dir / "summary.json"
    contacts = json.loads(summary_file.read_text()).get("contacts") or [] if summary_file.is_file() else []
    return _AnimationRun(sc, grid, log, paths, read_traffic(out_dir), None, read_light_states(out_dir), contacts,
                         float(sc.simulation.dt_s))


def _view_bounds_m(xs: np.ndarray, ys: np.ndarray) -> tuple[float, float, float, float]:
    """(x_lo, x_hi, y_lo, y_hi) of the overview: the points with a margin, no sliver for a straight route."""
    x_lo, x_hi = xs.min() - VIEW_MARGIN_M, xs.max() + VIEW_MARGIN_M
    y_lo, y_hi = ys.min() - VIEW_MARGIN_M, ys.max() + VIEW_MARGIN_M
    x_span, y_span = x_hi - x_lo, y_hi - y_lo
    grow_x = max(0.0, VIEW_MIN_ASPECT * y_span - x_span) / 2
    grow_y = max(0.0, VIEW_MIN_ASPECT * x_span - y_span) / 2
    return x_lo - grow_x, x_hi + grow_x, y_lo - grow_y, y_hi + grow_y


def _px(extent, px_per_m: float, xy) -> np.ndarray:
    """World points -> pixels of a picture whose top-left corner is (extent[0], extent[3]), unrounded."""
    xy = np.asarray(xy, float)
    return np.stack([(xy[..., 0] - extent[0]) * px_per_m, (extent[3] - xy[..., 1]) * px_per_m], -1)


def _ipx(extent, px_per_m, xy) -> np.ndarray:
    return np.round(_px(extent, px_per_m, xy)).astype(np.int32)


def _lay_out(run: _AnimationRun) -> _Layout:
    """The overview over the whole route (scaled to about OVERVIEW_PX) and the frame around it."""
    import cv2

    grid, log = run.grid, run.log
    cps = np.asarray(run.scenario.route.checkpoints, float).reshape(-1, 2)
    xs = np.concatenate([log["x_m"], cps[:, 0]] + [p[1][:, 0] for p in run.paths])
    ys = np.concatenate([log["y_m"], cps[:, 1]] + [p[1][:, 1] for p in run.paths])
    crop = map_crop(grid, *_view_bounds_m(xs, ys))
    ext = crop.extent
    w_m, h_m = ext[1] - ext[0], ext[3] - ext[2]
    scale = OVERVIEW_PX / max(w_m, h_m)          # px per m
    w = int(round(w_m * scale)) // 2 * 2
    h = int(round(h_m * scale)) // 2 * 2
    overview = np.ascontiguousarray(cv2.resize(colour_lut()[crop.codes], (w, h), interpolation=cv2.INTER_AREA
                                               if scale < 1 / grid.resolution_m else cv2.INTER_NEAREST))
    for _, xy in run.paths:
        cv2.polylines(overview, [_ipx(ext, scale, xy)], False, PATH_RGB, 2, cv2.LINE_AA)
    route_px = np.concatenate([_px(ext, scale, np.stack([log["x_m"], log["y_m"]], -1))]
                              + [_px(ext, scale, xy) for _, xy in run.paths])
    _scale_bar(overview, scale, route_px)
    frame_h = max(h, FRAME_MIN_H_PX)
    frame_h += frame_h % 2
    camera_fp, lidar_fp = _footprints(run.scenario)
    speed, stride = playback(len(log["tick"]), run.dt_s)
    legend = np.zeros((frame_h, LEGEND_W_PX, 3), np.uint8)
    _draw_legends(legend, codes_in(crop.codes), bool(run.lights))
    return _Layout(
        overview=overview, view_extent=ext, overview_px_per_m=scale,
        frame_w_px=w + PANEL_W_PX + LEGEND_W_PX, frame_h_px=frame_h,
        zoom_px_per_m=ZOOM_PX / (2 * ZOOM_HALF_M),
        trail_px=_px(ext, scale, np.stack([log["x_m"], log["y_m"]], -1)),
        camera_fp=camera_fp, lidar_fp=lidar_fp, light_centres=light_zone_centres(grid), legend=legend,
        speed=speed, stride=stride)


def _scale_bar(img: np.ndarray, px_per_m: float, route_px: np.ndarray) -> None:
    """A metre scale bar in the bottom corner of the overview that the route crosses least."""
    import cv2

    h, w = img.shape[:2]
    length_m = nice_length_m(0.25 * w / px_per_m)
    length_px = int(round(length_m * px_per_m))
    box_w, box_h = length_px + 24, 36

    def crossing(x0: int) -> int:
        return int(np.sum((route_px[:, 0] >= x0) & (route_px[:, 0] <= x0 + box_w) & (route_px[:, 1] >= h - box_h)))

    left = crossing(0) <= crossing(w - box_w)
    x0, y1 = (12 if left else w - box_w + 12), h - 12
    cv2.rectangle(img, (x0 - 4, y1 - 26), (x0 + length_px + 4, y1 + 4), (70, 70, 70), -1)
    cv2.rectangle(img, (x0, y1 - 6), (x0 + length_px, y1), (255, 255, 255), -1)
    for k in range(4):
        if k % 2:
            cv2.rectangle(img, (x0 + k * length_px // 4, y1 - 6), (x0 + (k + 1) * length_px // 4, y1), (0, 0, 0), -1)
    cv2.putText(img, f"{length_m:g} m", (x0, y1 - 10), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1,
                cv2.LINE_AA)


def _draw_legends(img: np.ndarray, codes: list[int], lights: bool) -> None:
    """The legend column: the occupancy colours (the one legend, report/legend.py), then what moves."""
    import cv2

    box = draw_occupancy_legend(img, codes, corner="top-left", scale=0.42)
    font = cv2.FONT_HERSHEY_SIMPLEX
    y = box[3] + 24
    cv2.putText(img, "on the map", (10, y), font, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
    entries = [("ego car", "box", EGO_RGB), ("other vehicle", "box", OTHER_VEHICLE_RGB),
               ("person", "disc", PERSON_RGB), ("planned path", "line", PATH_RGB), ("driven (trail)", "line", TRAIL_RGB),
               ("estimate", "disc", ESTIMATE_RGB), ("camera", "rim", CAMERA_RGB), ("lidar", "rim", LIDAR_RGB),
               ("contact", "ring", CONTACT_RGB)]
    if lights:
        entries += [(f"light {w}", "disc", light_rgb(s)) for s, w in (("r", "red"), ("y", "yellow"), ("g", "green"))]
    for label, kind, rgb in entries:
        y += 20
        c = (22, y - 5)
        if kind == "box":
            cv2.rectangle(img, (14, y - 11), (32, y), rgb, -1)
        elif kind == "disc":
            cv2.circle(img, c, 6, rgb, -1)
            cv2.circle(img, c, 6, (0, 0, 0), 1)
        elif kind == "line":
            cv2.line(img, (12, y - 5), (34, y - 5), rgb, 2)
        elif kind == "rim":
            cv2.rectangle(img, (14, y - 11), (32, y), rgb, 1)
        else:
            cv2.circle(img, c, 7, rgb, 2)
        cv2.putText(img, label, (42, y), font, 0.42, (255, 255, 255), 1, cv2.LINE_AA)


def _frames(run: _AnimationRun) -> Iterator[_Frame]:
    """Every stride-th log row at the run's playback speed, and the last row, with the traffic at its tick."""
    log = run.log
    n = len(log["tick"])
    _, stride = playback(n, run.dt_s)
    rows = list(range(0, n, stride))
    if rows[-1] != n - 1:
        rows.append(n - 1)
    no_traffic = (np.zeros((0, 4, 2)), np.zeros((0, 2)))
    for i in rows:
        others, persons = run.traffic.get(int(log["tick"][i]), no_traffic)
        yield _Frame(i, log["x_m"][i], log["y_m"][i], log["theta_rad"][i], others, persons, i == n - 1)


def _draw_world(img, run: _AnimationRun, lay: _Layout, f: _Frame, extent, px_per_m: float, zoomed: bool) -> None:
    """Lights, traffic, sensor footprints, contacts and the car onto a picture of the map (overview or zoom)."""
    import cv2

    x, y, th = f.x_m, f.y_m, f.theta_rad
    tick = int(run.log["tick"][f.row])
    lw = 2 if zoomed else 1
    for zone, state in run.lights.get(tick, {}).items():
        if zone in lay.light_centres:
            c = tuple(int(v) for v in _ipx(extent, px_per_m, lay.light_centres[zone]))
            r = max(5, int(1.2 * px_per_m)) if zoomed else 6
            cv2.circle(img, c, r, light_rgb(state), -1, cv2.LINE_AA)
            cv2.circle(img, c, r, (0, 0, 0), 1, cv2.LINE_AA)
    if len(f.others):
        polys = list(_ipx(extent, px_per_m, f.others))
        cv2.fillPoly(img, polys, OTHER_VEHICLE_RGB, cv2.LINE_AA)
        cv2.polylines(img, polys, True, (60, 60, 60), 1, cv2.LINE_AA)
    pr = max(2 if zoomed else 4, int(round(PERSON_RADIUS_M * px_per_m)))  # seen in the overview too
    for q in _ipx(extent, px_per_m, f.persons):
        cv2.circle(img, (int(q[0]), int(q[1])), pr, PERSON_RGB, -1, cv2.LINE_AA)
        cv2.circle(img, (int(q[0]), int(q[1])), pr, (0, 0, 0), 1, cv2.LINE_AA)
    for poly, col in ((lay.camera_fp, CAMERA_RGB), (lay.lidar_fp, LIDAR_RGB)):
        cv2.polylines(img, [_ipx(extent, px_per_m, _to_world(poly, x, y, th))], True, col, 1, cv2.LINE_AA)
    t_now = float(run.log["time_s"][f.row])
    for c in run.contacts:
        since = t_now - float(c.get("time_s", 0.0))
        if since < 0:
            continue
        q = tuple(int(v) for v in _ipx(extent, px_per_m, (c["x_m"], c["y_m"])))
        if since <= CONTACT_FLASH_S:  # a ring that pulses for CONTACT_FLASH_S, then a cross stays
            phase = int(since / run.dt_s / max(1, lay.stride)) % 2
            r = (22 if zoomed else 14) + 6 * phase
            cv2.circle(img, q, r, CONTACT_RGB if phase == 0 else (255, 255, 255), 3, cv2.LINE_AA)
            cv2.putText(img, "CONTACT", (q[0] + r + 2, q[1] - r), cv2.FONT_HERSHEY_SIMPLEX, 0.5, CONTACT_RGB, 2,
                        cv2.LINE_AA)
        cv2.drawMarker(img, q, CONTACT_RGB, cv2.MARKER_TILTED_CROSS, 12 if zoomed else 9, 2)
    car = _ipx(extent, px_per_m, _car_polygon(x, y, th, run.scenario.vehicle))
    if zoomed:
        cv2.polylines(img, [car], True, EGO_RGB, lw, cv2.LINE_AA)
    else:
        cv2.fillPoly(img, [car], EGO_RGB, cv2.LINE_AA)
        cv2.circle(img, tuple(int(v) for v in _ipx(extent, px_per_m, (x, y))), 5, EGO_RGB, 1, cv2.LINE_AA)


def _draw_overview(run: _AnimationRun, lay: _Layout, f: _Frame) -> np.ndarray:
    """The overview with the trail so far, the lights, the traffic, the contacts and the car."""
    import cv2

    ov = lay.overview.copy()
    cv2.polylines(ov, [np.round(lay.trail_px[: f.row + 1]).astype(np.int32)], False, TRAIL_RGB, 1, cv2.LINE_AA)
    _draw_world(ov, run, lay, f, lay.view_extent, lay.overview_px_per_m, zoomed=False)
    return ov


def _draw_zoom(run: _AnimationRun, lay: _Layout, f: _Frame) -> np.ndarray:
    """+-ZOOM_HALF_M around the car at full map resolution: paths, lights, traffic, footprints, car, estimate."""
    import cv2

    log = run.log
    x, y = f.x_m, f.y_m
    crop = map_crop(run.grid, x - ZOOM_HALF_M, x + ZOOM_HALF_M, y - ZOOM_HALF_M, y + ZOOM_HALF_M)
    ext = crop.extent
    zs = ZOOM_PX / (ext[1] - ext[0])
    zoom = np.ascontiguousarray(cv2.resize(colour_lut()[crop.codes], (ZOOM_PX, int(round((ext[3] - ext[2]) * zs))),
                                           interpolation=cv2.INTER_NEAREST))
    for _, xy in run.paths:
        near = np.hypot(xy[:, 0] - x, xy[:, 1] - y) < 1.5 * ZOOM_HALF_M
        if near.any():
            cv2.polylines(zoom, [_ipx(ext, zs, xy[near])], False, PATH_RGB, 1, cv2.LINE_AA)
    _draw_world(zoom, run, lay, f, ext, zs, zoomed=True)
    ex, ey = log["est_x_m"][f.row], log["est_y_m"][f.row]
    cv2.circle(zoom, tuple(int(q) for q in _ipx(ext, zs, np.array([ex, ey]))), 3, ESTIMATE_RGB, -1)
    return cv2.resize(zoom, (ZOOM_PX, ZOOM_PX)) if zoom.shape[0] != ZOOM_PX else zoom


def _frame_labels(log: dict[str, np.ndarray], i: int) -> list[str]:
    """The flags raised at row i, the control reason, a lost GPS fix and the event, in that order."""
    labels = [flag_words(name) for name in FLAG_COLUMNS if name in log and log[name][i] > 0]
    labels.append(f"control: {reason_words(str(log['reason'][i]))}")
    if log["gps_fix"][i] == 0:
        labels.append("no GPS fix")
    if isinstance(log["event"][i], str) and log["event"][i]:
        labels.append(f"EVENT: {log['event'][i]}")
    return labels


def gauge_ticks_kmh(max_kmh: float) -> list[float]:
    """Tick values of the speed gauge: 0 to the car's maximum in steps of 5 or 10 km/h (or 2 for slow cars)."""
    step = 2.0 if max_kmh <= 12 else 5.0 if max_kmh <= 40 else 10.0
    ticks = list(np.arange(0.0, max_kmh + 1e-9, step))
    if ticks[-1] < max_kmh - 1e-9:
        ticks.append(max_kmh)
    return [float(v) for v in ticks]


def _draw_gauge(img, cx: int, cy: int, rad: int, v_kmh: float, max_kmh: float) -> None:
    """A half-dial from 0 (left) to the car's maximum (right), ticks labelled in km/h, needle at the speed."""
    import cv2

    font = cv2.FONT_HERSHEY_SIMPLEX
    cv2.ellipse(img, (cx, cy), (rad, rad), 0, 180, 360, (200, 200, 200), 2)
    for val in gauge_ticks_kmh(max_kmh):
        a = math.pi * (1 - val / max_kmh)
        p0 = (int(cx + (rad - 8) * math.cos(a)), int(cy - (rad - 8) * math.sin(a)))
        p1 = (int(cx + rad * math.cos(a)), int(cy - rad * math.sin(a)))
        cv2.line(img, p0, p1, (220, 220, 220), 2)
        text = f"{val:g}"
        (tw, th), _ = cv2.getTextSize(text, font, 0.38, 1)
        pt = (int(cx + (rad + 14) * math.cos(a) - tw / 2), int(cy - (rad + 14) * math.sin(a) + th / 2))
        cv2.putText(img, text, pt, font, 0.38, (220, 220, 220), 1, cv2.LINE_AA)
    frac = min(1.0, max(0.0, v_kmh / max_kmh))
    ang = math.pi * (1 - frac)
    cv2.line(img, (cx, cy), (int(cx + (rad - 4) * math.cos(ang)), int(cy - (rad - 4) * math.sin(ang))),
             (255, 80, 80), 3, cv2.LINE_AA)
    cv2.putText(img, "km/h", (cx - 18, cy - 18), font, 0.4, (180, 180, 180), 1, cv2.LINE_AA)
    cv2.putText(img, f"{v_kmh:4.1f} km/h", (cx - 55, cy + 25), font, 0.6, (255, 255, 255), 1, cv2.LINE_AA)


def _draw_panel(img: np.ndarray, run: _AnimationRun, lay: _Layout, f: _Frame, zoom: np.ndarray) -> None:
    """The panel right of the overview: the framed zoom, labels, then speed gauge, energy bar, clock, playback."""
    import cv2

    font = cv2.FONT_HERSHEY_SIMPLEX
    log, i = run.log, f.row
    w, frame_h = lay.overview_w_px, lay.frame_h_px
    img[10:10 + ZOOM_PX, w + 10:w + 10 + ZOOM_PX] = zoom
    cv2.rectangle(img, (w + 9, 9), (w + 10 + ZOOM_PX, 10 + ZOOM_PX), (255, 255, 255), 1)
    cv2.putText(img, f"zoom +-{ZOOM_HALF_M:g} m", (w + 14, 26), font, 0.4, (255, 255, 255), 1)
    labels = _frame_labels(log, i)
    for j, text in enumerate(labels[:8]):
        cv2.putText(img, text, (w + 20, ZOOM_PX + 40 + 20 * j), font, 0.5, (255, 255, 0), 1, cv2.LINE_AA)
    if f.last:  # the last frame says how the run ended
        cv2.putText(img, "end of the run", (w + 20, ZOOM_PX + 40 + 20 * min(len(labels), 8)), font, 0.5,
                    (255, 255, 255), 1, cv2.LINE_AA)
    cx, cy, rad = w + PANEL_W_PX // 2, frame_h - 130, 80
    _draw_gauge(img, cx, cy, rad, float(log["v_mps"][i]) * 3.6, run.scenario.vehicle.max_speed_kmh)
    e_share = log["energy_J"][i] / max(log["energy_J"][0], 1e-9)
    cv2.rectangle(img, (w + 20, cy + 38), (w + 20 + int(260 * max(0.0, e_share)), cy + 50), (0, 200, 0), -1)
    cv2.rectangle(img, (w + 20, cy + 38), (w + 280, cy + 50), (200, 200, 200), 1)
    cv2.putText(img, f"t = {log['time_s'][i]:6.1f} s   energy {100 * e_share:5.1f} %", (w + 20, cy + 70), font,
                0.45, (255, 255, 255), 1)
    cv2.putText(img, f"playback {lay.speed:g}x real time", (w + 20, cy + 95), font, 0.55, (255, 255, 255), 1,
                cv2.LINE_AA)


def _draw_frame(run: _AnimationRun, lay: _Layout, f: _Frame) -> np.ndarray:
    """One RGB frame (frame_h_px, frame_w_px, 3): the overview, the panel, the legends."""
    import cv2

    img = np.zeros((lay.frame_h_px, lay.frame_w_px, 3), np.uint8)
    img[:lay.overview_h_px, :lay.overview_w_px] = _draw_overview(run, lay, f)
    _draw_panel(img, run, lay, f, _draw_zoom(run, lay, f))
    img[:, lay.frame_w_px - LEGEND_W_PX:] = lay.legend
    cv2.putText(img, f"{lay.speed:g}x", (lay.overview_w_px - 70, 30), cv2.FONT_HERSHEY_SIMPLEX, 0.9,
                (0, 0, 0), 4, cv2.LINE_AA)
    cv2.putText(img, f"{lay.speed:g}x", (lay.overview_w_px - 70, 30), cv2.FONT_HERSHEY_SIMPLEX, 0.9,
                (255, 255, 255), 2, cv2.LINE_AA)
    return img


def _encode(out_dir: Path, fmt: str, frames: Iterable[np.ndarray]) -> Path:
    """Write the frames at FPS as animation.mp4 (H.264) or .gif ("auto" = mp4, GIF when there is no ffmpeg)."""
    import imageio.v2 as imageio

    fmt = fmt if fmt != "auto" else "mp4"
    path = out_dir / f"animation.{fmt}"
    try:
        writer = (imageio.get_writer(path, fps=FPS, codec="libx264", quality=6, macro_block_size=2)
                  if fmt == "mp4" else imageio.get_writer(path, mode="I", duration=1.0 / FPS, loop=0))
    except Exception:  # no ffmpeg: fall back to GIF
        path = out_dir / "animation.gif"
        writer = imageio.get_writer(path, mode="I", duration=1.0 / FPS, loop=0)
    with writer:
        for img in frames:
            writer.append_data(img)
    return path


def write_animation(out_dir: Path, fmt: str = "auto") -> Path:
    """The seed's display, after the run: map + path + car with its sensor footprints, a zoom, a gauge, labels.

    Stages: load the run folder, lay out the frame, then draw each frame and encode it as it comes.
    """
    out_dir = Path(out_dir)
    run = _load_animation_run(out_dir)
    layout = _lay_out(run)
    return _encode(out_dir, fmt, (_draw_frame(run, layout, f) for f in _frames(run)))


def animation_frame(out_dir: Path, time_s: float) -> np.ndarray:
    """The frame the animation shows at ``time_s`` of the run (RGB), for stills (docs, checks)."""
    run = _load_animation_run(Path(out_dir))
    layout = _lay_out(run)
    frames = list(_frames(run))
    t = run.log["time_s"]
    f = min(frames, key=lambda fr: abs(float(t[fr.row]) - time_s))
    return _draw_frame(run, layout, f)
