"""Where a lanes-mode path may run: on admissible road and within a corridor around the lane centre line.

Safety layers of the whole map would cost more than the whole plan (an OSM
campus is 30 M cells); the route needs them only near its centre line. So the
centre line is cut into pieces of :data:`CHUNK_M`, each gets a small window of
the grid with one distance transform to off-road (admissible = farther than
the forbidden distance, as :func:`.safety.safety_layers`) and one to the
centre line. The results go into tiles of :data:`TILE` x :data:`TILE` cells
that exist only near the route; a lookup is a plain cell read, and a cell in
no tile is not admissible.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from cosim.guidance.safety import safety_layers
from cosim.world.grid import OccupancyGrid

#: length of centre line per window (m)
CHUNK_M = 15.0
#: tile side (cells)
TILE = 64


@dataclass
class TiledMask:
    """A boolean layer of a grid's shape held as the tiles that have a True cell (others all False)."""

    shape: tuple[int, int]
    slot: np.ndarray                # (ceil(H/TILE), ceil(W/TILE)) int32, -1 = no tile
    tiles: np.ndarray               # (n, TILE, TILE) bool

    def at(self, rc: np.ndarray) -> np.ndarray:
        """Values at fractional (row, col) cells (nearest cell), False off the grid."""
        idx = np.floor(np.asarray(rc, float) + 0.5).astype(np.int64)
        h, w = self.shape
        ok = (idx[:, 0] >= 0) & (idx[:, 0] < h) & (idx[:, 1] >= 0) & (idx[:, 1] < w)
        out = np.zeros(len(idx), bool)
        r, c = idx[ok, 0], idx[ok, 1]
        slot = self.slot[r // TILE, c // TILE]
        has = slot >= 0
        vals = np.zeros(len(r), bool)
        vals[has] = self.tiles[slot[has], r[has] % TILE, c[has] % TILE]
        out[ok] = vals
        return out


class _TileWriter:
    def __init__(self, shape: tuple[int, int]):
        self.shape = shape
        self.slot = np.full((-(-shape[0] // TILE), -(-shape[1] // TILE)), -1, np.int32)
        self.tiles: list[np.ndarray] = []

    def or_window(self, r0: int, c0: int, mask: np.ndarray) -> None:
        r1, c1 = r0 + mask.shape[0], c0 + mask.shape[1]
        for tr in range(r0 // TILE, (r1 - 1) // TILE + 1):
            for tc in range(c0 // TILE, (c1 - 1) // TILE + 1):
                a0, a1 = max(r0, tr * TILE), min(r1, (tr + 1) * TILE)
                b0, b1 = max(c0, tc * TILE), min(c1, (tc + 1) * TILE)
                part = mask[a0 - r0:a1 - r0, b0 - c0:b1 - c0]
                if self.slot[tr, tc] < 0:
                    if not part.any():
                        continue
                    self.slot[tr, tc] = len(self.tiles)
                    self.tiles.append(np.zeros((TILE, TILE), bool))
                self.tiles[self.slot[tr, tc]][a0 - tr * TILE:a1 - tr * TILE, b0 - tc * TILE:b1 - tc * TILE] |= part

    def done(self) -> TiledMask:
        tiles = np.stack(self.tiles) if self.tiles else np.zeros((0, TILE, TILE), bool)
        return TiledMask(shape=self.shape, slot=self.slot, tiles=tiles)


@dataclass
class LaneCorridor:
    """Admissible road near the route, and that within each corridor of the centre line."""

    grid: OccupancyGrid
    road_admissible: TiledMask
    within: list[TiledMask]

    def admissible_of(self, corridor: int):
        """``admissible_of(xy) -> bool array`` for corridor number ``corridor``."""
        mask = self.within[corridor]

        def check(xy: np.ndarray) -> np.ndarray:
            return mask.at(self.grid.world_to_cell_float(xy))
        return check

    def on_road(self, xy: np.ndarray) -> np.ndarray:
        """Per point: on admissible road (farther than the forbidden distance from off-road)."""
        return self.road_admissible.at(self.grid.world_to_cell_float(xy))


def lane_corridor(grid: OccupancyGrid, centre_xy: np.ndarray, corridors_m: list[np.ndarray],
                  forbidden_distance_m: float) -> LaneCorridor:
    """The layers for a dense centre line (points <= a cell apart) and per-point corridor half-widths."""
    res = grid.resolution_m
    h, w = grid.shape
    road = _TileWriter((h, w))
    within = [_TileWriter((h, w)) for _ in corridors_m]
    reach_m = max(float(c.max()) for c in corridors_m)
    margin = int(math.ceil((reach_m + forbidden_distance_m) / res)) + 3
    rc_all = grid.world_to_cell(centre_xy)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(centre_xy, axis=0).T))])
    n_chunks = max(1, int(math.ceil(s[-1] / CHUNK_M)))
    bounds = np.searchsorted(s, np.linspace(0.0, s[-1], n_chunks + 1))
    spans = [(int(bounds[k]), int(max(bounds[k + 1], bounds[k] + 1))) for k in range(n_chunks)]
    # each chunk's cell box: a window looks for centre-line cells only in the chunks whose box meets it
    boxes = np.array([[rc_all[i0:i1 + 1, 0].min(), rc_all[i0:i1 + 1, 0].max(),
                       rc_all[i0:i1 + 1, 1].min(), rc_all[i0:i1 + 1, 1].max()] for i0, i1 in spans])
    for k, (i0, i1) in enumerate(spans):
        r0, r1 = max(0, int(boxes[k, 0]) - margin), min(h, int(boxes[k, 1]) + margin + 1)
        c0, c1 = max(0, int(boxes[k, 2]) - margin), min(w, int(boxes[k, 3]) + margin + 1)
        if r0 >= r1 or c0 >= c1:
            continue
        adm = safety_layers(grid.codes[r0:r1, c0:c1], res, 0.0, forbidden_distance_m).admissible
        # the centre line's cells in the window (all of the route's, so pieces that pass by count too)
        near = np.nonzero((boxes[:, 1] >= r0) & (boxes[:, 0] < r1) & (boxes[:, 3] >= c0) & (boxes[:, 2] < c1))[0]
        cand = rc_all[np.unique(np.concatenate([np.arange(spans[j][0], spans[j][1] + 1) for j in near]))] \
            if len(near) else rc_all[:0]
        inside = (cand[:, 0] >= r0) & (cand[:, 0] < r1) & (cand[:, 1] >= c0) & (cand[:, 1] < c1)
        line = np.ones((r1 - r0, c1 - c0), np.uint8)
        line[cand[inside, 0] - r0, cand[inside, 1] - c0] = 0
        # a 5x5 mask is within 2 % of the exact distance: enough for a corridor of tenths of a metre
        d_centre = cv2.distanceTransform(line, cv2.DIST_L2, cv2.DIST_MASK_5) * np.float32(res)
        road.or_window(r0, c0, adm)
        for writer, corridor in zip(within, corridors_m):
            writer.or_window(r0, c0, adm & (d_centre <= np.float32(corridor[i0:i1 + 1].max())))
    return LaneCorridor(grid=grid, road_admissible=road.done(), within=[m.done() for m in within])
