"""The seed's figures of a run (matplotlib, Agg): paths on the map, errors, speed and steering, covariance,
energy, events. Reads only the run folder (log, summary, paths, traffic) and the map it names: never
re-simulated. Every time axis spans the whole run (0 to its last tick)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from dataclasses import dataclass

from cosim.control._core import GRAVITY_MPS2
from cosim.report.outcome import flag_words, ordered_reasons, reason_words
from cosim.report.path_map import map_figure
from cosim.report.run_files import load_run, read_light_states
from cosim.report.run_view import true_runs
from cosim.report.runlog import FLAG_COLUMNS
from cosim.report.summary import cross_track_errors


#: resolution of every written figure (dots per inch)
DPI = 110


@dataclass(frozen=True)
class AxesBox:
    """Where one axes sits in a written PNG: its box in pixels (x0, y0 top-left, x1, y1; rows grow down) and the
    data limits it spans, so a point (x, y) of the data is at pixel x0 + (x - xlim0) / (xlim1 - xlim0) * width."""

    box_px: tuple[float, float, float, float]
    xlim: tuple[float, float]
    ylim: tuple[float, float]

    def pixel(self, x: float, y: float) -> tuple[float, float]:
        x0, y0, x1, y1 = self.box_px
        return (x0 + (x - self.xlim[0]) / (self.xlim[1] - self.xlim[0]) * (x1 - x0),
                y1 - (y - self.ylim[0]) / (self.ylim[1] - self.ylim[0]) * (y1 - y0))


@dataclass(frozen=True)
class FigureLayout:
    """A written figure: its file, its size in pixels (width, height) and its axes."""

    path: Path
    size_px: tuple[int, int]
    axes: tuple[AxesBox, ...]


def save_figure(fig, path: Path) -> FigureLayout:
    """Draw and write ``fig`` at its own dpi (no tight cropping, so the axes sit where they were drawn)."""
    import matplotlib.pyplot as plt

    fig.canvas.draw()
    w_px, h_px = fig.canvas.get_width_height()
    boxes = []
    for ax in fig.axes:
        b = ax.get_window_extent()
        boxes.append(AxesBox((b.x0, h_px - b.y1, b.x1, h_px - b.y0), tuple(ax.get_xlim()), tuple(ax.get_ylim())))
    fig.savefig(path, dpi=fig.dpi)
    plt.close(fig)
    return FigureLayout(Path(path), (int(w_px), int(h_px)), tuple(boxes))


def run_span_s(log: dict[str, np.ndarray]) -> tuple[float, float]:
    """(0, end) of the run's time axis: the last tick's end."""
    t = np.asarray(log["time_s"], float)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.1
    return 0.0, float(t[-1] + dt) if len(t) else dt


def event_rows(log: dict[str, np.ndarray], dry_mu: float) -> list[tuple[str, np.ndarray, str]]:
    """(row name in words, per-tick on/off, group) of events.png: the control reasons that bound the speed
    (every one seen but cruise), the sensor flags, wet road and no GPS fix."""
    rows = []
    reasons = np.asarray([str(r) for r in log["reason"]], dtype=object)
    for r in ordered_reasons(reasons):
        if r != "cruise":
            rows.append((reason_words(r), reasons == r, "control"))
    for f in FLAG_COLUMNS:
        if f in log:
            rows.append((flag_words(f), np.asarray(log[f]) > 0, "sensors"))
    rows.append(("wet road", np.asarray(log["mu"]) < dry_mu, "world"))
    rows.append(("no GPS fix", np.asarray(log["gps_fix"]) == 0, "sensors"))
    return rows


def write_plots(out_dir: Path) -> dict[str, FigureLayout]:
    """The seed's figures: paths on the map, errors, speed and steering, covariance, energy, events
    (file name -> where it was written and where its axes sit)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    sc, grid, log, paths = load_run(out_dir)
    summary_file = out_dir / "summary.json"
    summary = json.loads(summary_file.read_text()) if summary_file.is_file() else {}
    t = log["time_s"]
    span = run_span_s(log)
    written: dict[str, FigureLayout] = {}

    def subplots(*args, **kw):
        return plt.subplots(*args, dpi=DPI, layout="constrained", **kw)

    def save(fig, name):
        written[name] = save_figure(fig, out_dir / name)

    # 1. planned vs driven vs estimated on the map, with markers, lights met and contact insets
    save(map_figure(sc, grid, log, paths, summary.get("contacts") or [], read_light_states(out_dir), DPI),
         "path_map.png")

    # 2. position errors
    cte = cross_track_errors(log, paths)
    est_err = np.hypot(log["est_x_m"] - log["x_m"], log["est_y_m"] - log["y_m"])
    fig, ax = subplots(2, 1, figsize=(10, 6), sharex=True)
    ax[0].plot(t, cte, color="tab:red")
    ax[0].set_ylabel("cross-track error [m]")
    ax[1].plot(t, est_err, color="tab:blue", label="|estimate - true|")
    ax[1].plot(t, np.sqrt(log["cov_xx"] + log["cov_yy"]), color="tab:gray", label="sqrt(Pxx + Pyy)")
    ax[1].set_ylabel("position error [m]")
    ax[1].set_xlabel("time [s]")
    ax[1].set_xlim(*span)
    ax[1].legend(fontsize=8)
    ax[0].set_title("tracking and estimation errors")
    save(fig, "errors.png")

    # 3. speed and wheel-turning speed
    fig, ax = subplots(2, 1, figsize=(10, 6), sharex=True)
    ax[0].plot(t, log["v_mps"] * 3.6, label="speed")
    ax[0].plot(t, log["v_cmd_mps"] * 3.6, lw=0.8, label="command")
    cap = np.where(np.isfinite(log["speed_cap_mps"]), log["speed_cap_mps"], np.nan) * 3.6
    ax[0].plot(t, np.minimum(cap, sc.vehicle.max_speed_kmh * 1.5), ":", lw=0.8, label="energy speed cap")
    ax[0].set_ylabel("km/h")
    ax[0].legend(fontsize=8)
    ax[1].plot(t, log["steer_rate_cmd_radps"], label="steering-rate command [rad/s]")
    ax[1].plot(t, log["phi_rad"], label="steering angle [rad]")
    ax[1].set_xlabel("time [s]")
    ax[1].set_xlim(*span)
    ax[1].legend(fontsize=8)
    ax[0].set_title("speed and wheel-turning speed")
    save(fig, "speed_steering.png")

    # 4. covariance
    fig, ax = subplots(1, 2, figsize=(11, 4))
    ax[0].semilogy(t, np.sqrt(log["cov_xx"]), label="sigma x [m]")
    ax[0].semilogy(t, np.sqrt(log["cov_yy"]), label="sigma y [m]")
    ax[0].semilogy(t, np.sqrt(log["cov_tt"]), label="sigma theta [rad]")
    ax[0].set_xlabel("time [s]")
    ax[0].set_xlim(*span)
    ax[0].legend(fontsize=8)
    ax[0].set_title("estimate covariance")
    ax[1].scatter(np.sqrt(log["cov_xx"] + log["cov_yy"]), est_err, s=3, c=t, cmap="viridis")
    ax[1].set_xlabel("sqrt(Pxx + Pyy) [m]")
    ax[1].set_ylabel("position error [m]")
    ax[1].set_title("covariance vs error (colour: time)")
    save(fig, "covariance.png")

    # 5. energy, power and what limits acceleration and braking
    save(_energy_figure(subplots, sc, log, summary, span), "energy.png")

    # 6. events on a time line spanning the whole run
    save(_events_figure(subplots, sc, log, span), "events.png")
    return written


def _energy_figure(subplots, sc, log, summary, span):
    t = log["time_s"]
    fig, ax = subplots(3, 1, figsize=(10, 8), sharex=True)
    used = (log["energy_J"][0] - log["energy_J"]) / 3600.0
    dist = summary.get("distance_driven_m") or 0.0
    used_total = summary.get("energy_used_J")
    per_km = (used_total / 3600.0) / (dist / 1000.0) if used_total is not None and dist > 0 else float("nan")
    ax[0].plot(t, log["energy_J"] / 1e6, color="tab:green")
    ax[0].set_ylabel("energy left [MJ]")
    ax0b = ax[0].twinx()
    ax0b.plot(t, used, color="tab:gray", lw=0.8)
    ax0b.set_ylabel("used [Wh]", color="tab:gray")
    ax[0].set_title(f"battery: {per_km:.1f} Wh/km over {dist / 1000:.3f} km "
                    f"({(used_total or 0) / 1e3:.1f} kJ used)")
    ax[1].plot(t, log["power_W"] / 1e3, color="tab:purple")
    ax[1].axhline(0, color="black", lw=0.5)
    ax[1].set_ylabel("power [kW]")
    ax[1].set_title("power drawn by the vehicle FMU (ours: mass*|a|*v + idle P0; braking draws like accelerating, "
                    "no regeneration: the spikes are braking at mu*g)", fontsize=8)
    a_max = sc.vehicle.max_accel_mps2
    brake = -np.asarray(log["mu"], float) * GRAVITY_MPS2
    ax[2].plot(t, log["a_mps2"], color="tab:blue", lw=0.9, label="acceleration")
    ax[2].axhline(a_max, color="tab:orange", ls="--", lw=1.0,
                  label=f"max_accel {a_max:g} m/s2: bounds driving only")
    ax[2].plot(t, brake, color="tab:red", ls="--", lw=1.0,
               label=f"braking limit mu*g ({sc.events.dry_mu * GRAVITY_MPS2:.1f} m/s2 dry): tyre grip, "
                     "a physical limit")
    ax[2].set_ylabel("acceleration [m/s2]")
    ax[2].set_xlabel("time [s]")
    ax[2].set_xlim(*span)
    ax[2].legend(fontsize=7, loc="lower right")
    return fig


def _events_figure(subplots, sc, log, span):
    t = np.asarray(log["time_s"], float)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.1
    rows = event_rows(log, sc.events.dry_mu)
    colours = {"control": "tab:red", "sensors": "tab:blue", "world": "tab:cyan"}
    fig, ax = subplots(figsize=(11, 0.38 * len(rows) + 2.2))
    for i, (name, on, group) in enumerate(rows):
        y = len(rows) - 1 - i
        runs = true_runs(on)
        ax.broken_barh([(t[a], (b - a + 1) * dt) for a, b in runs], (y - 0.35, 0.7), color=colours[group])
        total = on.sum() * dt
        ax.text(span[1], y, f" {total:.1f} s", va="center", fontsize=7)
    for tt, e in zip(t, log["event"]):
        if isinstance(e, str) and e:
            ax.axvline(tt, color="black", lw=0.8, ls="--")
            ax.text(tt, len(rows) - 0.4, e, fontsize=7, rotation=90, va="bottom")
    ax.set_yticks(range(len(rows)), [f"{name}" for name, _, _ in reversed(rows)])
    for lbl, (_, _, group) in zip(ax.get_yticklabels(), list(reversed(rows))):
        lbl.set_color(colours[group])
    ax.set_xlim(*span)
    ax.set_ylim(-0.6, len(rows) + 1.2)
    ax.set_xlabel("time [s]")
    ax.grid(axis="x", alpha=0.3)
    ax.set_title(f"events over the whole run, 0 to {span[1]:.1f} s (red: what bound the speed; blue: sensor flags; "
                 "right: seconds on)", fontsize=9)
    return fig
