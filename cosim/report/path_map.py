"""path_map.png: the planned, driven and estimated paths on the map, readable at campus and OSM scale.

Distinct line styles (planned: thick dashed yellow; driven: solid red; estimated: dotted cyan; each with a
dark rim), start and goal markers, every contact as a numbered magenta cross with a zoom inset around it,
the lights the car met drawn in the colour they showed then (a wait at a red, the entry into the zone), the
ticks without a GPS fix, and the legend of the occupancy colours. Reads only what the run wrote.
"""

from __future__ import annotations


import numpy as np

from cosim.report.legend import add_occupancy_legend, codes_in
from cosim.report.map_render import colour_lut
from cosim.report.run_view import LIGHT_WORDS, light_rgb, light_zone_centres, lights_met, map_crop

#: margin of the view around everything the run used (m); half side of a contact's zoom inset (m)
VIEW_MARGIN_M = 15.0
INSET_HALF_M = 8.0
#: at most this many contact insets (the rest are still marked and numbered)
MAX_INSETS = 4
CONTACT_COLOUR = "#ff00ff"
#: colour and style of each line, also used by the tests to find them in the written image
PLANNED_STYLE = {"color": "#ffd700", "lw": 5.0, "ls": (0, (4, 2))}
DRIVEN_STYLE = {"color": "#ff2020", "lw": 1.6, "ls": "-"}
ESTIMATED_STYLE = {"color": "#7cfc00", "lw": 1.3, "ls": (0, (1, 1.5))}


def _rimmed(lw: float):
    from matplotlib import patheffects
    return [patheffects.Stroke(linewidth=lw + 1.6, foreground="black", alpha=0.7), patheffects.Normal()]


def view_bounds_m(points: list[np.ndarray], margin_m: float = VIEW_MARGIN_M) -> tuple[float, float, float, float]:
    """(x_lo, x_hi, y_lo, y_hi) around every point given (arrays (N, 2)), with a margin."""
    allp = np.concatenate([np.asarray(p, float).reshape(-1, 2) for p in points if len(p)])
    return (float(allp[:, 0].min() - margin_m), float(allp[:, 0].max() + margin_m),
            float(allp[:, 1].min() - margin_m), float(allp[:, 1].max() + margin_m))


def draw_path_map(ax, grid, log, paths, checkpoints, contacts, light_states=None, with_legends=True,
                  bounds=None) -> None:
    """The map, the paths, the markers on ``ax``; ``bounds`` (x_lo, x_hi, y_lo, y_hi) or the run's area."""
    driven = np.stack([log["x_m"], log["y_m"]], -1)
    est = np.stack([log["est_x_m"], log["est_y_m"]], -1)
    if bounds is None:
        bounds = view_bounds_m([driven, est, checkpoints] + [xy for _, xy in paths])
    crop = map_crop(grid, *bounds)
    ax.imshow(colour_lut()[crop.codes], extent=crop.extent, interpolation="nearest", origin="upper")
    for i, (t0, xy) in enumerate(paths):
        style = dict(PLANNED_STYLE) if i == 0 else {**PLANNED_STYLE, "color": "#ff9900"}
        ax.plot(xy[:, 0], xy[:, 1], **style, path_effects=_rimmed(style["lw"]), zorder=3,
                label="planned" if i == 0 else f"replan from tick {t0}")
    ax.plot(driven[:, 0], driven[:, 1], **DRIVEN_STYLE, zorder=4, label="driven (true)")
    ax.plot(est[:, 0], est[:, 1], **ESTIMATED_STYLE, zorder=5, label="estimated")
    nofix = np.asarray(log["gps_fix"]) == 0
    if nofix.any():
        ax.plot(driven[nofix, 0], driven[nofix, 1], ".", color="orange", ms=2.5, zorder=5, label="no GPS fix")
    cps = np.asarray(checkpoints, float).reshape(-1, 2)
    ax.plot(cps[0, 0], cps[0, 1], "^", color="#00ff66", mec="black", ms=11, zorder=7, label="start")
    ax.plot(cps[-1, 0], cps[-1, 1], "*", color="white", mec="black", ms=15, zorder=7, label="goal")
    if len(cps) > 2:
        ax.plot(cps[1:-1, 0], cps[1:-1, 1], "D", color="white", mec="black", ms=6, zorder=7, label="checkpoint")
    _draw_lights(ax, grid, log, light_states, 0.02 * (bounds[1] - bounds[0]))
    for k, c in enumerate(contacts, start=1):
        ax.plot(c["x_m"], c["y_m"], "X", color=CONTACT_COLOUR, mec="black", ms=12, zorder=8,
                label="contact" if k == 1 else None)
        ax.annotate(str(k), (c["x_m"], c["y_m"]), xytext=(6, 6), textcoords="offset points", color="white",
                    fontsize=9, weight="bold", zorder=9,
                    bbox={"boxstyle": "round,pad=0.15", "fc": CONTACT_COLOUR, "ec": "black", "lw": 0.6})
    ax.set_xlim(bounds[0], bounds[1])
    ax.set_ylim(bounds[2], bounds[3])
    ax.set_aspect("equal")
    if with_legends:
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, title="paths and markers",
                  title_fontsize=8, framealpha=0.9)
        add_occupancy_legend(ax, codes_in(crop.codes), loc="lower left", bbox_to_anchor=(1.01, 0.0), fontsize=8)


def _draw_lights(ax, grid, log, light_states, step_m: float) -> None:
    """Each light met, at its zone's centre, in the colour it showed then; side by side when met twice."""
    centres = light_zone_centres(grid)
    met = [m for m in lights_met(log, light_states) if m.zone in centres]
    seen: dict[int, int] = {}
    shown_states = set()
    for m in met:
        k = seen.get(m.zone, 0)
        seen[m.zone] = k + 1
        x, y = centres[m.zone]
        label = None
        if m.state[:1] not in shown_states:
            shown_states.add(m.state[:1])
            label = f"light {LIGHT_WORDS.get(m.state[:1], m.state)} when met"
        ax.plot(x + step_m * k, y, "o", color=np.asarray(light_rgb(m.state)) / 255, mec="black", mew=1.2, ms=10,
                zorder=6, label=label)
        ax.annotate(f"{m.time_s:.0f} s", (x + step_m * k, y), xytext=(0, -13 - 10 * k), textcoords="offset points",
                    ha="center", fontsize=7, color="white", zorder=6,
                    bbox={"boxstyle": "round,pad=0.1", "fc": "black", "ec": "none", "alpha": 0.6})


def map_figure(sc, grid, log, paths, contacts, light_states=None, dpi: int = 110):
    """The path_map figure: the map view (axes 0), the legends right of it, a zoom inset per contact (at most
    MAX_INSETS, axes 1...) below it. Laid out by hand in inches, so the written PNG has the axes where drawn."""
    import matplotlib.pyplot as plt

    cps = np.asarray(sc.route.checkpoints, float)
    bounds = view_bounds_m([np.stack([log["x_m"], log["y_m"]], -1), cps] + [xy for _, xy in paths])
    w_m, h_m = bounds[1] - bounds[0], bounds[3] - bounds[2]
    map_w = 9.0 if w_m >= h_m else max(4.0, 9.0 * w_m / h_m)
    map_h = 9.0 if h_m >= w_m else max(4.0, 9.0 * h_m / w_m)
    insets = list(contacts[:MAX_INSETS])
    inset_in, left_in, right_in, top_in, gap_in = 2.6, 0.9, 2.5, 0.5, 0.6
    fig_w = max(left_in + map_w + right_in, 0.4 + len(insets) * (inset_in + 0.5))
    below_in = (inset_in + 0.9) if insets else 0.0
    fig_h = top_in + map_h + gap_in + below_in
    fig = plt.figure(figsize=(fig_w, fig_h), dpi=dpi)
    ax = fig.add_axes((left_in / fig_w, (gap_in + below_in) / fig_h, map_w / fig_w, map_h / fig_h))
    draw_path_map(ax, grid, log, paths, cps, contacts, light_states, bounds=bounds)
    ax.set_xlabel("x [m] (east)")
    ax.set_ylabel("y [m] (north)")
    ax.set_title(f"{sc.name}: planned, driven and estimated paths ({w_m:.0f} m x {h_m:.0f} m)")
    for k, c in enumerate(insets, start=1):
        iax = fig.add_axes(((0.5 + (k - 1) * (inset_in + 0.5)) / fig_w, 0.35 / fig_h, inset_in / fig_w,
                            inset_in / fig_h))
        b = (c["x_m"] - INSET_HALF_M, c["x_m"] + INSET_HALF_M, c["y_m"] - INSET_HALF_M, c["y_m"] + INSET_HALF_M)
        draw_path_map(iax, grid, log, paths, cps, contacts, light_states, with_legends=False, bounds=b)
        iax.set_title(" ".join(f"contact {k}: {c.get('kind')} {c.get('other_id') or ''}".split())
                      + f" at {c.get('time_s', 0):.1f} s",
                      fontsize=8)
        iax.tick_params(labelsize=6)
        for side in iax.spines.values():
            side.set_edgecolor(CONTACT_COLOUR)
            side.set_linewidth(2)
    return fig
