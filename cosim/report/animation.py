"""An animation of a run, after it (OpenCV frames, imageio): the seed's display with the map, the path, the car
and its sensor footprints, a zoom on the car, a speed gauge and event labels. Reads only the run folder and
the map it names."""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cosim.report.map_render import colour_lut
from cosim.report.run_files import load_run, read_traffic
from cosim.report.runlog import FLAG_COLUMNS
from cosim.scenario import Scenario
from cosim.world.grid import OccupancyGrid

#: animation: at most this many frames (the tick stride is chosen to fit), played at FPS
MAX_FRAMES = 300
FPS = 10
ZOOM_HALF_M = 10.0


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


#: animation layout: the panel right of the overview, the zoom square in it, the overview's long side
PANEL_W_PX = 300
ZOOM_PX = 280
OVERVIEW_PX = 640.0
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
    map_rgb: np.ndarray                                 # the whole map in colour (rows, cols, 3)


@dataclass(frozen=True)
class _Layout:
    """Where things go in every frame: the overview (a crop of the map, scaled, paths drawn) on the left,
    the panel (zoom, gauge, labels) on the right; the car's trail and sensor footprints precomputed."""

    overview: np.ndarray        # (height, width, 3), drawn on a copy each frame
    crop_row0: int
    crop_col0: int
    overview_px_per_cell: float
    frame_w_px: int
    frame_h_px: int
    zoom_half_cells: int
    zoom_px_per_cell: float
    trail_px: np.ndarray        # the true positions of every log row in overview pixels
    camera_fp: np.ndarray       # sensor footprints in the car's frame (4, 2)
    lidar_fp: np.ndarray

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
    sc, grid, log, paths = load_run(out_dir)
    if len(log["tick"]) == 0:
        raise ValueError(f"{out_dir}/log.csv has no rows: nothing to animate")
    return _AnimationRun(sc, grid, log, paths, read_traffic(out_dir), colour_lut()[grid.codes])


def _view_bounds_m(xs: np.ndarray, ys: np.ndarray) -> tuple[float, float, float, float]:
    """(x_lo, x_hi, y_lo, y_hi) of the overview: the points with a margin, no sliver for a straight route."""
    x_lo, x_hi = xs.min() - VIEW_MARGIN_M, xs.max() + VIEW_MARGIN_M
    y_lo, y_hi = ys.min() - VIEW_MARGIN_M, ys.max() + VIEW_MARGIN_M
    x_span, y_span = x_hi - x_lo, y_hi - y_lo
    grow_x = max(0.0, VIEW_MIN_ASPECT * y_span - x_span) / 2
    grow_y = max(0.0, VIEW_MIN_ASPECT * x_span - y_span) / 2
    return x_lo - grow_x, x_hi + grow_x, y_lo - grow_y, y_hi + grow_y


def _overview_px(grid, crop_row0: int, crop_col0: int, px_per_cell: float, xy) -> np.ndarray:
    """World points -> overview pixels (x = column, y = row), unrounded."""
    rc = grid.world_to_cell_float(np.asarray(xy, float))
    return np.stack([(rc[..., 1] - crop_col0 + 0.5) * px_per_cell, (rc[..., 0] - crop_row0 + 0.5) * px_per_cell],
                    -1)


def _lay_out(run: _AnimationRun) -> _Layout:
    """The overview over the area the run used (scaled to about OVERVIEW_PX) and the frame around it."""
    import cv2

    grid, log = run.grid, run.log
    xs = np.concatenate([log["x_m"]] + [p[1][:, 0] for p in run.paths])
    ys = np.concatenate([log["y_m"]] + [p[1][:, 1] for p in run.paths])
    x_lo, x_hi, y_lo, y_hi = _view_bounds_m(xs, ys)
    rc0 = grid.world_to_cell(np.array([x_lo, y_hi]))
    rc1 = grid.world_to_cell(np.array([x_hi, y_lo]))
    r0, c0 = max(0, rc0[0]), max(0, rc0[1])
    r1, c1 = min(grid.height, rc1[0] + 1), min(grid.width, rc1[1] + 1)
    crop = run.map_rgb[r0:r1, c0:c1]
    scale = OVERVIEW_PX / max(crop.shape[:2])
    w = int(round(crop.shape[1] * scale)) // 2 * 2
    h = int(round(crop.shape[0] * scale)) // 2 * 2
    overview = cv2.resize(crop, (w, h), interpolation=cv2.INTER_NEAREST)
    for _, xy in run.paths:
        px = _overview_px(grid, r0, c0, scale, xy)
        cv2.polylines(overview, [np.round(px).astype(np.int32)], False, (255, 255, 0), 1, cv2.LINE_AA)
    frame_h = max(h, 640)
    frame_h += frame_h % 2
    zoom_half = int(math.ceil(ZOOM_HALF_M / grid.resolution_m))
    camera_fp, lidar_fp = _footprints(run.scenario)
    return _Layout(
        overview=overview, crop_row0=r0, crop_col0=c0, overview_px_per_cell=scale,
        frame_w_px=w + PANEL_W_PX, frame_h_px=frame_h,
        zoom_half_cells=zoom_half, zoom_px_per_cell=ZOOM_PX / (2 * zoom_half + 1),
        trail_px=_overview_px(grid, r0, c0, scale, np.stack([log["x_m"], log["y_m"]], -1)),
        camera_fp=camera_fp, lidar_fp=lidar_fp)


def _frames(run: _AnimationRun) -> Iterator[_Frame]:
    """Every stride-th log row (at most MAX_FRAMES of them) with the traffic at its tick."""
    log = run.log
    n = len(log["tick"])
    stride = max(1, int(math.ceil(n / MAX_FRAMES)))
    no_traffic = (np.zeros((0, 4, 2)), np.zeros((0, 2)))
    for i in range(0, n, stride):
        others, persons = run.traffic.get(int(log["tick"][i]), no_traffic)
        yield _Frame(i, log["x_m"][i], log["y_m"][i], log["theta_rad"][i], others, persons, i + stride >= n)


def _draw_overview(run: _AnimationRun, lay: _Layout, f: _Frame) -> np.ndarray:
    """The overview with the trail so far, the sensor footprints, the traffic and the car."""
    import cv2

    def px(xy):
        return np.round(_overview_px(run.grid, lay.crop_row0, lay.crop_col0, lay.overview_px_per_cell, xy)
                        ).astype(np.int32)

    x, y, th = f.x_m, f.y_m, f.theta_rad
    ov = lay.overview.copy()
    cv2.polylines(ov, [np.round(lay.trail_px[: f.row + 1]).astype(np.int32)], False, (255, 0, 0), 1, cv2.LINE_AA)
    for poly, col in ((lay.camera_fp, (0, 200, 0)), (lay.lidar_fp, (255, 128, 0))):
        cv2.polylines(ov, [px(_to_world(poly, x, y, th))], True, col, 1)
    if len(f.others):
        cv2.fillPoly(ov, list(px(f.others)), (230, 230, 230))
    for q in px(f.persons):
        cv2.circle(ov, (int(q[0]), int(q[1])), 2, (255, 0, 255), -1)
    cv2.fillPoly(ov, [px(_car_polygon(x, y, th, run.scenario.vehicle))], (255, 0, 0))
    return ov


def _draw_zoom(run: _AnimationRun, lay: _Layout, f: _Frame) -> np.ndarray:
    """+-ZOOM_HALF_M around the car at full map resolution: paths, traffic, footprints, car, estimate."""
    import cv2

    grid, log = run.grid, run.log
    x, y, th = f.x_m, f.y_m, f.theta_rad
    half = lay.zoom_half_cells
    rc = grid.world_to_cell(np.array([x, y]))
    zr0, zc0 = rc[0] - half, rc[1] - half
    win = np.zeros((2 * half + 1, 2 * half + 1, 3), np.uint8)
    sr0, sc0 = max(0, zr0), max(0, zc0)
    sr1, sc1 = min(grid.height, zr0 + 2 * half + 1), min(grid.width, zc0 + 2 * half + 1)
    if sr1 > sr0 and sc1 > sc0:
        win[sr0 - zr0:sr1 - zr0, sc0 - zc0:sc1 - zc0] = run.map_rgb[sr0:sr1, sc0:sc1]
    zoom = cv2.resize(win, (ZOOM_PX, ZOOM_PX), interpolation=cv2.INTER_NEAREST)
    zs = lay.zoom_px_per_cell

    def zpx(xy):
        rcf = grid.world_to_cell_float(np.asarray(xy, float))
        return np.round(np.stack([(rcf[..., 1] - zc0 + 0.5) * zs, (rcf[..., 0] - zr0 + 0.5) * zs], -1)
                        ).astype(np.int32)

    for _, xy in run.paths:
        near = np.hypot(xy[:, 0] - x, xy[:, 1] - y) < 1.5 * ZOOM_HALF_M
        if near.any():
            cv2.polylines(zoom, [zpx(xy[near])], False, (255, 255, 0), 1, cv2.LINE_AA)
    for fp in f.others:
        cv2.fillPoly(zoom, [zpx(fp)], (230, 230, 230))
    for q in zpx(f.persons):
        cv2.circle(zoom, (int(q[0]), int(q[1])), max(2, int(0.3 * zs / grid.resolution_m)), (255, 0, 255), -1)
    for poly, col in ((lay.camera_fp, (0, 200, 0)), (lay.lidar_fp, (255, 128, 0))):
        cv2.polylines(zoom, [zpx(_to_world(poly, x, y, th))], True, col, 1, cv2.LINE_AA)
    cv2.polylines(zoom, [zpx(_car_polygon(x, y, th, run.scenario.vehicle))], True, (255, 0, 0), 2, cv2.LINE_AA)
    ex, ey = log["est_x_m"][f.row], log["est_y_m"][f.row]
    cv2.circle(zoom, tuple(int(q) for q in zpx(np.array([ex, ey]))), 3, (0, 255, 255), -1)
    return zoom


def _frame_labels(log: dict[str, np.ndarray], i: int) -> list[str]:
    """The flags raised at row i, the control reason, a lost GPS fix and the event, in that order."""
    labels = [name.replace("_", " ") for name in FLAG_COLUMNS if name in log and log[name][i] > 0]
    labels.append(f"control: {log['reason'][i]!s}")
    if log["gps_fix"][i] == 0:
        labels.append("no GPS fix")
    if isinstance(log["event"][i], str) and log["event"][i]:
        labels.append(f"EVENT: {log['event'][i]}")
    return labels


def _draw_panel(img: np.ndarray, run: _AnimationRun, lay: _Layout, f: _Frame, zoom: np.ndarray) -> None:
    """The panel right of the overview: the framed zoom, then speed gauge, energy bar, clock and labels."""
    import cv2

    font = cv2.FONT_HERSHEY_SIMPLEX
    log, i = run.log, f.row
    w, frame_h = lay.overview_w_px, lay.frame_h_px
    img[10:10 + ZOOM_PX, w + 10:w + 10 + ZOOM_PX] = zoom
    cv2.rectangle(img, (w + 9, 9), (w + 10 + ZOOM_PX, 10 + ZOOM_PX), (255, 255, 255), 1)
    cv2.putText(img, f"zoom +-{ZOOM_HALF_M:g} m", (w + 14, 26), font, 0.4, (255, 255, 255), 1)
    # speed gauge, energy bar and clock at the bottom of the panel
    cx, cy, rad = w + PANEL_W_PX // 2, frame_h - 110, 80
    frac = min(1.0, max(0.0, log["v_mps"][i] / run.scenario.vehicle.max_speed_mps))
    cv2.ellipse(img, (cx, cy), (rad, rad), 0, 180, 360, (200, 200, 200), 2)
    ang = math.pi * (1 - frac)
    cv2.line(img, (cx, cy), (int(cx + rad * math.cos(ang)), int(cy - rad * math.sin(ang))), (255, 80, 80), 3)
    cv2.putText(img, f"{log['v_mps'][i] * 3.6:4.1f} km/h", (cx - 55, cy + 25), font, 0.6, (255, 255, 255), 1)
    e_share = log["energy_J"][i] / max(log["energy_J"][0], 1e-9)
    cv2.rectangle(img, (w + 20, cy + 38), (w + 20 + int(260 * max(0.0, e_share)), cy + 50), (0, 200, 0), -1)
    cv2.rectangle(img, (w + 20, cy + 38), (w + 280, cy + 50), (200, 200, 200), 1)
    cv2.putText(img, f"t = {log['time_s'][i]:6.1f} s   energy {100 * e_share:5.1f} %", (w + 20, cy + 70), font,
                0.45, (255, 255, 255), 1)
    labels = _frame_labels(log, i)
    for j, text in enumerate(labels[:8]):
        cv2.putText(img, text, (w + 20, ZOOM_PX + 40 + 20 * j), font, 0.5, (255, 255, 0), 1, cv2.LINE_AA)
    if f.last:  # the last frame says how the run ended
        cv2.putText(img, "end of the run", (w + 20, ZOOM_PX + 40 + 20 * min(len(labels), 8)), font, 0.5,
                    (255, 255, 255), 1, cv2.LINE_AA)


def _draw_frame(run: _AnimationRun, lay: _Layout, f: _Frame) -> np.ndarray:
    """One RGB frame (frame_h_px, frame_w_px, 3): the overview on the left, the panel on the right."""
    img = np.zeros((lay.frame_h_px, lay.frame_w_px, 3), np.uint8)
    img[:lay.overview_h_px, :lay.overview_w_px] = _draw_overview(run, lay, f)
    _draw_panel(img, run, lay, f, _draw_zoom(run, lay, f))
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

