"""What the map pictures of a run share: the light zones' centres, the lights the car met (with the colour they
showed then), the light colours in the pictures, and a crop of the map around a view. Pure: grid and log in."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cosim.world.codes import Code
from cosim.world.grid import OccupancyGrid

#: RGB of a light's state as drawn on the pictures (SUMO's letters, lower-cased); '?' = unknown
LIGHT_RGB: dict[str, tuple[int, int, int]] = {"r": (230, 0, 0), "y": (255, 200, 0), "g": (0, 200, 0),
                                              "u": (255, 140, 0), "o": (160, 160, 160), "?": (160, 160, 160)}
LIGHT_WORDS = {"r": "red", "y": "yellow", "g": "green", "u": "red-yellow", "o": "off", "?": "unknown"}


def true_runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) index of each run of consecutive True values."""
    m = np.concatenate([[False], np.asarray(mask, bool), [False]])
    d = np.diff(m.astype(np.int8))
    return [(int(a), int(b)) for a, b in zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1)]


def light_rgb(state: str) -> tuple[int, int, int]:
    return LIGHT_RGB.get((state or "?")[:1].lower(), LIGHT_RGB["?"])


def light_zone_centres(grid: OccupancyGrid) -> dict[int, tuple[float, float]]:
    """World centre of each traffic-light zone (the mean of its cells; its polygon's mean without a zone layer)."""
    out: dict[int, tuple[float, float]] = {}
    lights = [z for z in grid.zones if int(z.code) == int(Code.TRAFFIC_LIGHT)]
    if not lights:
        return out
    if grid.zone_index is not None:
        rows, cols = np.nonzero(grid.zone_index)
        ids = grid.zone_index[rows, cols]
        for z in lights:
            sel = ids == z.index
            if sel.any():
                c = grid.cell_to_world(np.array([rows[sel].mean(), cols[sel].mean()]))
                out[z.index] = (float(c[0]), float(c[1]))
    for z in lights:
        if z.index not in out and z.polygon_xy_m:
            p = np.asarray(z.polygon_xy_m, float)
            out[z.index] = (float(p[:, 0].mean()), float(p[:, 1].mean()))
    return out


@dataclass(frozen=True)
class LightMeeting:
    """The car meeting a light: when, which zone, what it showed, and how (``wait`` starts a wait at a red,
    ``enter`` is the front entering the zone)."""

    row: int
    time_s: float
    zone: int
    state: str
    how: str


def lights_met(log: dict[str, np.ndarray], light_states: dict[int, dict[int, str]] | None = None
               ) -> list[LightMeeting]:
    """Each wait at a red light (control reason ``red_light``) and each entry of the front into a light zone,
    with the light's colour at that tick (the kept light states, else the log's ``front_light``)."""
    n = len(log.get("tick", ()))
    if not n or "front_code" not in log:
        return []
    light_states = light_states or {}
    codes = np.asarray(log["front_code"]).astype(int)
    zones = np.asarray(log["front_zone"]).astype(int)
    ticks = np.asarray(log["tick"]).astype(int)
    t = np.asarray(log["time_s"], float)
    in_light = np.where(codes == int(Code.TRAFFIC_LIGHT), zones, 0)
    out: list[LightMeeting] = []
    reason = np.asarray([str(r) for r in log.get("reason", [""] * n)], dtype=object)
    waiting = reason == "red_light"
    starts = np.flatnonzero(waiting & ~np.concatenate([[False], waiting[:-1]]))
    for i in starts:
        ahead = np.flatnonzero(in_light[i:])
        zone = int(in_light[i + ahead[0]]) if len(ahead) else 0
        state = light_states.get(int(ticks[i]), {}).get(zone, "r")
        out.append(LightMeeting(int(i), float(t[i]), zone, state, "wait"))
    entries = np.flatnonzero((in_light > 0) & (in_light != np.concatenate([[0], in_light[:-1]])))
    for i in entries:
        zone = int(in_light[i])
        state = light_states.get(int(ticks[i]), {}).get(zone) or str(log["front_light"][i] or "?")
        out.append(LightMeeting(int(i), float(t[i]), zone, state, "enter"))
    return sorted(out, key=lambda m: m.row)


@dataclass(frozen=True)
class MapCrop:
    """The codes of a rectangle of the map (cells outside the map are off-road) and its world extent."""

    codes: np.ndarray
    extent: tuple[float, float, float, float]   # (x_left, x_right, y_bottom, y_top) of the cell edges


def map_crop(grid: OccupancyGrid, x_lo: float, x_hi: float, y_lo: float, y_hi: float) -> MapCrop:
    """The cells covering [x_lo, x_hi] x [y_lo, y_hi]; the part off the map is filled with off-road."""
    r0, c0 = (int(v) for v in grid.world_to_cell(np.array([x_lo, y_hi])))
    r1, c1 = (int(v) + 1 for v in grid.world_to_cell(np.array([x_hi, y_lo])))
    codes = np.zeros((max(1, r1 - r0), max(1, c1 - c0)), np.uint8)
    sr0, sc0, sr1, sc1 = max(0, r0), max(0, c0), min(grid.height, r1), min(grid.width, c1)
    if sr1 > sr0 and sc1 > sc0:
        codes[sr0 - r0:sr1 - r0, sc0 - c0:sc1 - c0] = grid.codes[sr0:sr1, sc0:sc1]
    tl = grid.cell_to_world(np.array([r0 - 0.5, c0 - 0.5]))
    br = grid.cell_to_world(np.array([r1 - 0.5, c1 - 0.5]))
    return MapCrop(codes, (float(tl[0]), float(br[0]), float(br[1]), float(tl[1])))
