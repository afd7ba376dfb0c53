"""After a run: the seed's figures (matplotlib, Agg) and an animation of the run (OpenCV frames, imageio).

Both read only the run folder (scenario.toml, log.csv, plan_paths.csv, traffic.npz) and the
map it names, so they can be re-made for any finished or crashed run:
``python -m cosim.report.outputs RUN_DIR``.
"""

from __future__ import annotations

import csv
import math
import sys
from pathlib import Path

import numpy as np

from cosim.report.runlog import read_log

PATHS_FILE = "plan_paths.csv"
#: animation: at most this many frames (the tick stride is chosen to fit), played at FPS
MAX_FRAMES = 300
FPS = 10
ZOOM_HALF_M = 10.0


def write_paths(out_dir: Path, paths: list) -> Path:
    """The reference paths of the run (the plan, then each replan) with the tick they took over."""
    p = Path(out_dir) / PATHS_FILE
    with open(p, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["path", "start_tick", "x_m", "y_m", "heading_rad"])
        for i, (tick, path) in enumerate(paths):
            for (x, y), h in zip(np.asarray(path.xy, float), np.asarray(path.heading, float)):
                w.writerow([i, tick, repr(float(x)), repr(float(y)), repr(float(h))])
    return p


TRAFFIC_FILE = "traffic.npz"


def write_traffic(out_dir: Path, frames: list) -> Path:
    """Other vehicles' footprints and persons per tick (for the animation), as flat arrays with tick indices."""
    ticks = np.array([f[0] for f in frames], np.int64)
    nv = np.array([len(f[1]) for f in frames], np.int64)
    npers = np.array([len(f[2]) for f in frames], np.int64)
    veh = np.concatenate([np.asarray(f[1], float).reshape(-1, 4, 2) for f in frames]) if nv.sum() else np.zeros((0, 4, 2))
    per = np.concatenate([np.asarray(f[2], float).reshape(-1, 2) for f in frames]) if npers.sum() else np.zeros((0, 2))
    p = Path(out_dir) / TRAFFIC_FILE
    np.savez_compressed(p, ticks=ticks, n_vehicles=nv, n_persons=npers, vehicles=veh, persons=per)
    return p


def read_traffic(out_dir: Path) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """tick -> (vehicle footprints (V, 4, 2), person positions (P, 2)); empty when the run kept none."""
    p = Path(out_dir) / TRAFFIC_FILE
    if not p.is_file():
        return {}
    d = np.load(p)
    iv = np.concatenate([[0], np.cumsum(d["n_vehicles"])])
    ip = np.concatenate([[0], np.cumsum(d["n_persons"])])
    return {int(t): (d["vehicles"][iv[i]:iv[i + 1]], d["persons"][ip[i]:ip[i + 1]]) for i, t in enumerate(d["ticks"])}


def read_paths(out_dir: Path) -> list[tuple[int, np.ndarray]]:
    p = Path(out_dir) / PATHS_FILE
    if not p.is_file():
        return []
    rows = np.loadtxt(p, delimiter=",", skiprows=1, ndmin=2)
    out = []
    for i in np.unique(rows[:, 0]).astype(int):
        sel = rows[:, 0] == i
        out.append((int(rows[sel, 1][0]), rows[sel][:, 2:4]))
    return out


def _load(out_dir: Path):
    from cosim.scenario import load_scenario, resolve_map_dir
    from cosim.world.grid import OccupancyGrid

    sc = load_scenario(out_dir / "scenario.toml")
    grid = OccupancyGrid.load(resolve_map_dir(sc, out_dir))  # the run's copy keeps its paths absolute
    return sc, grid, read_log(out_dir / "log.csv"), read_paths(out_dir)


def _map_rgb(grid) -> np.ndarray:
    from cosim.report.map_render import colour_lut

    return colour_lut()[grid.codes]


def cross_track_errors(log: dict[str, np.ndarray], paths: list[tuple[int, np.ndarray]]) -> np.ndarray:
    """Per log row: distance from the true position to the path in force at that tick (nearest sample)."""
    from scipy.spatial import cKDTree

    t = log["tick"].astype(int)
    out = np.full(len(t), np.nan)
    starts = [p[0] for p in paths] + [10 ** 12]
    pts = np.stack([log["x_m"], log["y_m"]], -1)
    for (t0, xy), t1 in zip(paths, starts[1:]):
        sel = (t >= t0) & (t < t1)
        if sel.any():
            out[sel] = cKDTree(xy).query(pts[sel])[0]
    return out


FLAG_ROWS = ("red_light", "stop_sign", "person", "crosswalk", "speed_limit", "inherent_collision",
             "proximity_collision", "gps_lost", "kidnap_detected")


def write_plots(out_dir: Path) -> list[Path]:
    """The seed's figures: paths on the map, errors, speed and steering, covariance, energy, events."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    sc, grid, log, paths = _load(out_dir)
    t = log["time_s"]
    written = []

    def save(fig, name):
        p = out_dir / name
        fig.savefig(p, dpi=110, bbox_inches="tight")
        plt.close(fig)
        written.append(p)

    # 1. planned vs driven vs estimated on the map, GPS-less ticks marked
    xmin, ymin, xmax, ymax = grid.bounds_xy_m
    xs = np.concatenate([log["x_m"], log["est_x_m"]] + [p[1][:, 0] for p in paths])
    ys = np.concatenate([log["y_m"], log["est_y_m"]] + [p[1][:, 1] for p in paths])
    pad = 15.0
    fig, ax = plt.subplots(figsize=(9, 9))
    ax.imshow(_map_rgb(grid), extent=(xmin, xmax, ymin, ymax), interpolation="nearest")
    for i, (t0, xy) in enumerate(paths):
        ax.plot(xy[:, 0], xy[:, 1], "--", color="yellow", lw=1.5, label="planned" if i == 0 else f"replan @ {t0}")
    ax.plot(log["x_m"], log["y_m"], "-", color="red", lw=1.2, label="driven (true)")
    ax.plot(log["est_x_m"], log["est_y_m"], "-", color="cyan", lw=0.8, alpha=0.8, label="estimated")
    nofix = log["gps_fix"] == 0
    if nofix.any():
        ax.plot(log["x_m"][nofix], log["y_m"][nofix], ".", color="orange", ms=2, label="no GPS fix")
    cps = np.asarray(sc.route.checkpoints, float)
    ax.plot(cps[:, 0], cps[:, 1], "D", color="white", mec="black", ms=6, label="checkpoints")
    ax.set_xlim(max(xmin, xs.min() - pad), min(xmax, xs.max() + pad))
    ax.set_ylim(max(ymin, ys.min() - pad), min(ymax, ys.max() + pad))
    ax.set_xlabel("x [m] (east)")
    ax.set_ylabel("y [m] (north)")
    ax.set_title(f"{sc.name}: planned, driven and estimated paths")
    ax.legend(loc="best", fontsize=8)
    save(fig, "path_map.png")

    # 2. position errors
    cte = cross_track_errors(log, paths)
    est_err = np.hypot(log["est_x_m"] - log["x_m"], log["est_y_m"] - log["y_m"])
    fig, ax = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    ax[0].plot(t, cte, color="tab:red")
    ax[0].set_ylabel("cross-track error [m]")
    ax[1].plot(t, est_err, color="tab:blue", label="|estimate - true|")
    ax[1].plot(t, np.sqrt(log["cov_xx"] + log["cov_yy"]), color="tab:gray", label="sqrt(Pxx + Pyy)")
    ax[1].set_ylabel("position error [m]")
    ax[1].set_xlabel("time [s]")
    ax[1].legend(fontsize=8)
    ax[0].set_title("tracking and estimation errors")
    save(fig, "errors.png")

    # 3. speed and wheel-turning speed
    fig, ax = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    ax[0].plot(t, log["v_mps"] * 3.6, label="speed")
    ax[0].plot(t, log["v_cmd_mps"] * 3.6, lw=0.8, label="command")
    cap = np.where(np.isfinite(log["speed_cap_mps"]), log["speed_cap_mps"], np.nan) * 3.6
    ax[0].plot(t, np.minimum(cap, sc.vehicle.max_speed_kmh * 1.5), ":", lw=0.8, label="speed cap")
    ax[0].set_ylabel("km/h")
    ax[0].legend(fontsize=8)
    ax[1].plot(t, log["steer_rate_cmd_radps"], label="steering-rate command [rad/s]")
    ax[1].plot(t, log["phi_rad"], label="steering angle [rad]")
    ax[1].set_xlabel("time [s]")
    ax[1].legend(fontsize=8)
    ax[0].set_title("speed and wheel-turning speed")
    save(fig, "speed_steering.png")

    # 4. covariance
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    ax[0].semilogy(t, np.sqrt(log["cov_xx"]), label="sigma x [m]")
    ax[0].semilogy(t, np.sqrt(log["cov_yy"]), label="sigma y [m]")
    ax[0].semilogy(t, np.sqrt(log["cov_tt"]), label="sigma theta [rad]")
    ax[0].set_xlabel("time [s]")
    ax[0].legend(fontsize=8)
    ax[0].set_title("estimate covariance")
    ax[1].scatter(np.sqrt(log["cov_xx"] + log["cov_yy"]), est_err, s=3, c=t, cmap="viridis")
    ax[1].set_xlabel("sqrt(Pxx + Pyy) [m]")
    ax[1].set_ylabel("position error [m]")
    ax[1].set_title("covariance vs error (colour: time)")
    save(fig, "covariance.png")

    # 5. energy
    fig, ax = plt.subplots(2, 1, figsize=(10, 5), sharex=True)
    ax[0].plot(t, log["energy_J"] / 1e6)
    ax[0].set_ylabel("energy left [MJ]")
    ax[1].plot(t, log["power_W"] / 1e3)
    ax[1].set_ylabel("power [kW]")
    ax[1].set_xlabel("time [s]")
    ax[0].set_title("battery")
    save(fig, "energy.png")

    # 6. events on a time line
    rows = [r for r in FLAG_ROWS if r in log]
    fig, ax = plt.subplots(figsize=(10, 0.45 * len(rows) + 1.8))
    for i, name in enumerate(rows):
        on = log[name] > 0
        ax.fill_between(t, i - 0.35, i + 0.35, where=on, step="mid", color=f"C{i % 10}")
    mu_wet = log["mu"] < sc.events.dry_mu
    ax.fill_between(t, len(rows) - 0.35, len(rows) + 0.35, where=mu_wet, step="mid", color="tab:blue", alpha=0.5)
    for tt, e in zip(t, log["event"]):
        if isinstance(e, str) and e:
            ax.axvline(tt, color="black", lw=0.8, ls="--")
            ax.text(tt, len(rows) + 0.6, e, fontsize=7, rotation=90, va="bottom")
    ax.set_yticks(range(len(rows) + 1), list(rows) + ["wet road"])
    ax.set_xlabel("time [s]")
    ax.set_title("events")
    ax.set_ylim(-0.6, len(rows) + 2.5)
    save(fig, "events.png")
    return written


# ----------------------------------------------------------------------------- animation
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


def write_animation(out_dir: Path, fmt: str = "auto") -> Path:
    """The seed's display, after the run: map + path + car with its sensor footprints, a zoom, a gauge, labels."""
    import cv2
    import imageio.v2 as imageio

    out_dir = Path(out_dir)
    sc, grid, log, paths = _load(out_dir)
    base = _map_rgb(grid)
    n = len(log["tick"])
    if n == 0:
        raise ValueError(f"{out_dir}/log.csv has no rows: nothing to animate")
    # the overview: the area the run used, scaled to about 640 px
    xs = np.concatenate([log["x_m"]] + [p[1][:, 0] for p in paths])
    ys = np.concatenate([log["y_m"]] + [p[1][:, 1] for p in paths])
    x_lo, x_hi, y_lo, y_hi = xs.min() - 15, xs.max() + 15, ys.min() - 15, ys.max() + 15
    # no sliver of a view for a straight route: each side at least 60 % of the other
    for lo, hi, other in (("x_lo", "x_hi", y_hi - y_lo), ("y_lo", "y_hi", x_hi - x_lo)):
        span = {"x_lo": x_hi - x_lo, "y_lo": y_hi - y_lo}[lo]
        grow = max(0.0, 0.6 * other - span) / 2
        if lo == "x_lo":
            x_lo, x_hi = x_lo - grow, x_hi + grow
        else:
            y_lo, y_hi = y_lo - grow, y_hi + grow
    rc0 = grid.world_to_cell(np.array([x_lo, y_hi]))
    rc1 = grid.world_to_cell(np.array([x_hi, y_lo]))
    r0, c0 = max(0, rc0[0]), max(0, rc0[1])
    r1, c1 = min(grid.height, rc1[0] + 1), min(grid.width, rc1[1] + 1)
    crop = base[r0:r1, c0:c1]
    scale = 640.0 / max(crop.shape[:2])
    W = int(round(crop.shape[1] * scale)) // 2 * 2
    H = int(round(crop.shape[0] * scale)) // 2 * 2
    overview = cv2.resize(crop, (W, H), interpolation=cv2.INTER_NEAREST)

    def to_px(xy):  # world -> overview pixel (x=col, y=row)
        rc = grid.world_to_cell_float(np.asarray(xy, float))
        return np.stack([(rc[..., 1] - c0 + 0.5) * scale, (rc[..., 0] - r0 + 0.5) * scale], -1)

    for _, xy in paths:
        cv2.polylines(overview, [np.round(to_px(xy)).astype(np.int32)], False, (255, 255, 0), 1, cv2.LINE_AA)
    panel_w = 300
    frame_w, frame_h = W + panel_w, max(H, 640)
    frame_h += frame_h % 2
    zoom_px = 280
    zoom_scale_cell = grid.resolution_m * zoom_px / (2 * ZOOM_HALF_M)  # px per cell in the zoom
    cam_fp, lid_fp = _footprints(sc)
    v_max = sc.vehicle.max_speed_mps
    stride = max(1, int(math.ceil(n / MAX_FRAMES)))
    fmt = fmt if fmt != "auto" else "mp4"
    path = out_dir / f"animation.{fmt}"
    try:
        writer = (imageio.get_writer(path, fps=FPS, codec="libx264", quality=6, macro_block_size=2)
                  if fmt == "mp4" else imageio.get_writer(path, mode="I", duration=1.0 / FPS, loop=0))
    except Exception:  # no ffmpeg: fall back to GIF
        path = out_dir / "animation.gif"
        writer = imageio.get_writer(path, mode="I", duration=1.0 / FPS, loop=0)
    font = cv2.FONT_HERSHEY_SIMPLEX
    trail = to_px(np.stack([log["x_m"], log["y_m"]], -1))
    traffic = read_traffic(out_dir)
    with writer:
        for i in range(0, n, stride):
            x, y, th = log["x_m"][i], log["y_m"][i], log["theta_rad"][i]
            img = np.zeros((frame_h, frame_w, 3), np.uint8)
            ov = overview.copy()
            cv2.polylines(ov, [np.round(trail[: i + 1]).astype(np.int32)], False, (255, 0, 0), 1, cv2.LINE_AA)
            for poly, col in ((cam_fp, (0, 200, 0)), (lid_fp, (255, 128, 0))):
                cv2.polylines(ov, [np.round(to_px(_to_world(poly, x, y, th))).astype(np.int32)], True, col, 1)
            others, persons = traffic.get(int(log["tick"][i]), (np.zeros((0, 4, 2)), np.zeros((0, 2))))
            if len(others):
                cv2.fillPoly(ov, list(np.round(to_px(others)).astype(np.int32)), (230, 230, 230))
            for q in np.round(to_px(persons)).astype(np.int32):
                cv2.circle(ov, (int(q[0]), int(q[1])), 2, (255, 0, 255), -1)
            cv2.fillPoly(ov, [np.round(to_px(_car_polygon(x, y, th, sc.vehicle))).astype(np.int32)], (255, 0, 0))
            img[:H, :W] = ov
            # zoom: +-ZOOM_HALF_M around the car, drawn at full resolution
            rc = grid.world_to_cell(np.array([x, y]))
            half = int(math.ceil(ZOOM_HALF_M / grid.resolution_m))
            zr0, zc0 = rc[0] - half, rc[1] - half
            win = np.zeros((2 * half + 1, 2 * half + 1, 3), np.uint8)
            sr0, sc0 = max(0, zr0), max(0, zc0)
            sr1, sc1 = min(grid.height, zr0 + 2 * half + 1), min(grid.width, zc0 + 2 * half + 1)
            if sr1 > sr0 and sc1 > sc0:
                win[sr0 - zr0:sr1 - zr0, sc0 - zc0:sc1 - zc0] = base[sr0:sr1, sc0:sc1]
            zoom = cv2.resize(win, (zoom_px, zoom_px), interpolation=cv2.INTER_NEAREST)
            zs = zoom_px / (2 * half + 1)

            def zpx(xy):
                rcf = grid.world_to_cell_float(np.asarray(xy, float))
                return np.round(np.stack([(rcf[..., 1] - zc0 + 0.5) * zs, (rcf[..., 0] - zr0 + 0.5) * zs], -1)
                                ).astype(np.int32)

            for _, xy in paths:
                near = np.hypot(xy[:, 0] - x, xy[:, 1] - y) < 1.5 * ZOOM_HALF_M
                if near.any():
                    cv2.polylines(zoom, [zpx(xy[near])], False, (255, 255, 0), 1, cv2.LINE_AA)
            for fp in others:
                cv2.fillPoly(zoom, [zpx(fp)], (230, 230, 230))
            for q in zpx(persons):
                cv2.circle(zoom, (int(q[0]), int(q[1])), max(2, int(0.3 * zs / grid.resolution_m)), (255, 0, 255), -1)
            for poly, col in ((cam_fp, (0, 200, 0)), (lid_fp, (255, 128, 0))):
                cv2.polylines(zoom, [zpx(_to_world(poly, x, y, th))], True, col, 1, cv2.LINE_AA)
            cv2.polylines(zoom, [zpx(_car_polygon(x, y, th, sc.vehicle))], True, (255, 0, 0), 2, cv2.LINE_AA)
            ex, ey = log["est_x_m"][i], log["est_y_m"][i]
            cv2.circle(zoom, tuple(int(q) for q in zpx(np.array([ex, ey]))), 3, (0, 255, 255), -1)
            img[10:10 + zoom_px, W + 10:W + 10 + zoom_px] = zoom
            cv2.rectangle(img, (W + 9, 9), (W + 10 + zoom_px, 10 + zoom_px), (255, 255, 255), 1)
            cv2.putText(img, f"zoom +-{ZOOM_HALF_M:g} m", (W + 14, 26), font, 0.4, (255, 255, 255), 1)
            # speed gauge, energy bar and clock at the bottom of the panel
            cx, cy, rad = W + panel_w // 2, frame_h - 110, 80
            frac = min(1.0, max(0.0, log["v_mps"][i] / v_max))
            cv2.ellipse(img, (cx, cy), (rad, rad), 0, 180, 360, (200, 200, 200), 2)
            ang = math.pi * (1 - frac)
            cv2.line(img, (cx, cy), (int(cx + rad * math.cos(ang)), int(cy - rad * math.sin(ang))), (255, 80, 80), 3)
            cv2.putText(img, f"{log['v_mps'][i] * 3.6:4.1f} km/h", (cx - 55, cy + 25), font, 0.6, (255, 255, 255), 1)
            e_share = log["energy_J"][i] / max(log["energy_J"][0], 1e-9)
            cv2.rectangle(img, (W + 20, cy + 38), (W + 20 + int(260 * max(0.0, e_share)), cy + 50), (0, 200, 0), -1)
            cv2.rectangle(img, (W + 20, cy + 38), (W + 280, cy + 50), (200, 200, 200), 1)
            cv2.putText(img, f"t = {log['time_s'][i]:6.1f} s   energy {100 * e_share:5.1f} %", (W + 20, cy + 70), font,
                        0.45, (255, 255, 255), 1)
            labels = [name.replace("_", " ") for name in FLAG_ROWS if name in log and log[name][i] > 0]
            reason = str(log["reason"][i])
            labels.append(f"control: {reason}")
            if log["gps_fix"][i] == 0:
                labels.append("no GPS fix")
            if isinstance(log["event"][i], str) and log["event"][i]:
                labels.append(f"EVENT: {log['event'][i]}")
            for j, text in enumerate(labels[:8]):
                cv2.putText(img, text, (W + 20, zoom_px + 40 + 20 * j), font, 0.5, (255, 255, 0), 1, cv2.LINE_AA)
            if i + stride >= n:  # the last frame says how the run ended
                cv2.putText(img, "end of the run", (W + 20, zoom_px + 40 + 20 * min(len(labels), 8)), font, 0.5,
                            (255, 255, 255), 1, cv2.LINE_AA)
            writer.append_data(img)
    return path


def write_figures(out_dir: Path, plots: bool = True, animation: bool = True) -> list[str]:
    """Plots and animation of a run folder; returns the problems met (each also printed), [] when all went well."""
    problems = []
    for wanted, fn, what in ((plots, write_plots, "plots"), (animation, write_animation, "animation")):
        if not wanted:
            continue
        try:
            fn(Path(out_dir))
        except Exception as e:  # noqa: BLE001 - a figure must not lose the run; the problem is reported
            msg = f"{what}: {type(e).__name__}: {e}"
            print(f"warning: {msg}", file=sys.stderr)
            problems.append(msg)
    return problems


if __name__ == "__main__":
    for d in sys.argv[1:]:
        print(write_figures(Path(d)) or f"{d}: figures written")
