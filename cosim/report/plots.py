"""The seed's figures of a run (matplotlib, Agg): paths on the map, errors, speed and steering, covariance,
energy, events. Reads only the run folder and the map it names."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cosim.report.map_render import colour_lut
from cosim.report.run_files import load_run
from cosim.report.runlog import FLAG_COLUMNS
from cosim.report.summary import cross_track_errors

def write_plots(out_dir: Path) -> list[Path]:
    """The seed's figures: paths on the map, errors, speed and steering, covariance, energy, events."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    sc, grid, log, paths = load_run(out_dir)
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
    ax.imshow(colour_lut()[grid.codes], extent=(xmin, xmax, ymin, ymax), interpolation="nearest")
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
    rows = [r for r in FLAG_COLUMNS if r in log]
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


