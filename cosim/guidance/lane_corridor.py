"""Where a lanes-mode path may run: on admissible road and within a corridor around the lane centre line.

Safety layers of the whole map would cost more than the whole plan (an OSM
campus is 30 M cells); the route needs them only near its centre line. So the
centre line is cut into pieces of :data:`CHUNK_M`, each gets a small window of
the grid with one erosion of the road (admissible = farther than the
forbidden distance, :func:`.safety.safety_layers` to the bit) and one distance
transform to the centre line. The results go into tiles (one bit per layer) of :data:`TILE` x :data:`TILE` cells
that exist only near the route; a lookup is a plain cell read, and a cell in
no tile is not admissible.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from cosim.guidance.safety import admissible_u8_by_erosion
from cosim.world.grid import OccupancyGrid

#: length of centre line per window (m)
CHUNK_M = 15.0
#: tile side (cells), a power of two
TILE = 128
_SHIFT = TILE.bit_length() - 1


@dataclass
class TiledBits:
    """Up to 8 boolean layers of a grid's shape, one bit each, held as the tiles that have a set bit (others 0).

    ``slot`` is the tile table with a row and a column of padding on each side, flattened: every block of
    the grid with no stored tile, and the blocks of the rows and columns next to the grid, point to the
    last tile of ``cells``, all zero. A lookup is two gathers, with no masks for cells off the grid or in
    no tile.
    """

    shape: tuple[int, int]
    slot: np.ndarray                # ((ceil(H/TILE) + 2) * (ceil(W/TILE) + 2),) int64 tile of each block
    slot_cols: int                  # ceil(W/TILE) + 2, the padded table's row length
    cells: np.ndarray               # ((n + 1) * TILE * TILE,) uint8, the n tiles then one all-zero tile

    def at(self, rows: np.ndarray, cols: np.ndarray, bit: int) -> np.ndarray:
        """Layer ``bit`` at integer cells, False off the grid."""
        h, w = self.shape
        r, c = rows, cols
        # off the grid by more than a cell is the same as by one: the row -1 or h (column -1 or w) is all zero
        if len(r) and (r.min() < -1 or r.max() > h or c.min() < -1 or c.max() > w):
            r = np.minimum(np.maximum(r, -1), h)   # (np.clip's wrapper costs more than the clip here)
            c = np.minimum(np.maximum(c, -1), w)
        block = r >> _SHIFT
        block *= self.slot_cols
        block += c >> _SHIFT
        block += self.slot_cols + 1   # the padding row and column before the grid
        flat = self.slot.take(block)
        flat <<= 2 * _SHIFT
        flat += (r & (TILE - 1)) << _SHIFT
        flat += c & (TILE - 1)
        vals = self.cells.take(flat)
        vals &= np.uint8(1 << bit)
        return vals != 0


class _TileWriter:
    def __init__(self, shape: tuple[int, int]):
        self.shape = shape
        self.slot = np.full((-(-shape[0] // TILE), -(-shape[1] // TILE)), -1, np.int64)
        self.tiles: list[np.ndarray] = []

    def or_window(self, r0: int, c0: int, bits: np.ndarray) -> None:
        r1, c1 = r0 + bits.shape[0], c0 + bits.shape[1]
        for tr in range(r0 >> _SHIFT, ((r1 - 1) >> _SHIFT) + 1):
            a0, a1 = max(r0, tr * TILE), min(r1, (tr + 1) * TILE)
            rows = bits[a0 - r0:a1 - r0]
            for tc in range(c0 >> _SHIFT, ((c1 - 1) >> _SHIFT) + 1):
                b0, b1 = max(c0, tc * TILE), min(c1, (tc + 1) * TILE)
                part = rows[:, b0 - c0:b1 - c0]
                k = self.slot[tr, tc]
                if k < 0:
                    if not part.any():
                        continue
                    k = self.slot[tr, tc] = len(self.tiles)
                    self.tiles.append(np.zeros((TILE, TILE), np.uint8))
                tile = self.tiles[k][a0 - tr * TILE:a1 - tr * TILE, b0 - tc * TILE:b1 - tc * TILE]
                np.bitwise_or(tile, part, out=tile)

    def done(self) -> TiledBits:
        n = len(self.tiles)
        cells = np.concatenate([*(t.ravel() for t in self.tiles), np.zeros(TILE * TILE, np.uint8)])
        rows, cols = self.slot.shape
        slot = np.full((rows + 2, cols + 2), n, np.int64)
        slot[1:-1, 1:-1] = np.where(self.slot < 0, n, self.slot)
        return TiledBits(shape=self.shape, slot=slot.ravel(), slot_cols=cols + 2, cells=cells)


@dataclass
class LaneCorridor:
    """Admissible road near the route, and that within each corridor of the centre line."""

    grid: OccupancyGrid
    layers: TiledBits               # bit 0: admissible road; bit 1 + k: that within corridor k

    def _at(self, xy: np.ndarray, bit: int) -> np.ndarray:
        # the grid's world_to_cell (the same arithmetic), without stacking rows and columns
        x0, y0 = self.grid.origin_xy_m
        res = self.grid.resolution_m
        cols = np.floor((xy[:, 0] - x0) / res + 0.5).astype(np.int64)
        rows = np.floor((y0 - xy[:, 1]) / res + 0.5).astype(np.int64)
        return self.layers.at(rows, cols, bit)

    def admissible_of(self, corridor: int):
        """``admissible_of(xy) -> bool array`` for corridor number ``corridor``."""
        def check(xy: np.ndarray) -> np.ndarray:
            return self._at(np.asarray(xy, float), 1 + corridor)
        return check

    def on_road(self, xy: np.ndarray) -> np.ndarray:
        """Per point: on admissible road (farther than the forbidden distance from off-road)."""
        return self._at(np.asarray(xy, float), 0)


def lane_corridor(grid: OccupancyGrid, centre_xy: np.ndarray, corridors_m: list[np.ndarray],
                  forbidden_distance_m: float) -> LaneCorridor:
    """The layers for a dense centre line (points <= a cell apart) and per-point corridor half-widths."""
    res = grid.resolution_m
    h, w = grid.shape
    if len(corridors_m) > 7:
        raise ValueError(f"lane_corridor: at most 7 corridors fit the layer bits, got {len(corridors_m)}")
    layers = _TileWriter((h, w))
    reach_m = max(float(c.max()) for c in corridors_m)
    margin = int(math.ceil((reach_m + forbidden_distance_m) / res)) + 3
    rc_all = grid.world_to_cell(centre_xy)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(centre_xy, axis=0).T))])
    n_chunks = max(1, int(math.ceil(s[-1] / CHUNK_M)))
    bounds = np.searchsorted(s, np.linspace(0.0, s[-1], n_chunks + 1))
    spans = [(int(bounds[k]), int(max(bounds[k + 1], bounds[k] + 1))) for k in range(n_chunks)]
    # each chunk's cell box: a window looks for centre-line cells only in the chunks whose box meets it
    # (reduceat over the pairs start, end + 1; one row more so that an end + 1 past the last point is an index)
    pairs = np.array(spans).ravel() + np.tile([0, 1], n_chunks)
    padded = np.vstack([rc_all, rc_all[-1:]])
    lo, hi = np.minimum.reduceat(padded, pairs)[::2], np.maximum.reduceat(padded, pairs)[::2]
    boxes = np.column_stack([lo[:, 0], hi[:, 0], lo[:, 1], hi[:, 1]])
    # each chunk's corridor half-widths: their largest over the chunk's points, as float32 for the transform
    per_point = np.column_stack(corridors_m)
    widest = np.float32(np.maximum.reduceat(np.vstack([per_point, per_point[-1:]]), pairs)[::2])
    # every window, and which chunks' boxes meet it: a window looks for centre-line cells in those only
    win_r0, win_r1 = np.maximum(0, boxes[:, 0] - margin), np.minimum(h, boxes[:, 1] + margin + 1)
    win_c0, win_c1 = np.maximum(0, boxes[:, 2] - margin), np.minimum(w, boxes[:, 3] + margin + 1)
    meets = ((boxes[None, :, 1] >= win_r0[:, None]) & (boxes[None, :, 0] < win_r1[:, None])
             & (boxes[None, :, 3] >= win_c0[:, None]) & (boxes[None, :, 2] < win_c1[:, None]))
    starts, stops = pairs[::2], pairs[1::2]
    for k in range(n_chunks):
        r0, r1, c0, c1 = int(win_r0[k]), int(win_r1[k]), int(win_c0[k]), int(win_c1[k])
        if r0 >= r1 or c0 >= c1:
            continue
        bits = admissible_u8_by_erosion(grid.codes[r0:r1, c0:c1], res, forbidden_distance_m)   # bit 0
        # the centre line's cells in the window (all of the route's, so pieces that pass by count too):
        # the points of the chunks that meet it, a slice per run of consecutive chunks
        # (a cell listed twice is cleared twice: no need to make the indices unique)
        near = np.flatnonzero(meets[k])
        if len(near) and near[-1] - near[0] == len(near) - 1:
            cand = rc_all[starts[near[0]]:stops[near[-1]]]
        else:
            runs = np.split(near, np.flatnonzero(np.diff(near) != 1) + 1) if len(near) else []
            cand = np.concatenate([rc_all[starts[run[0]]:stops[run[-1]]] for run in runs] or [rc_all[:0]])
        off = cand - np.array([r0, c0])
        # a negative offset is huge as uint64
        inside = (off.view(np.uint64) < np.array([r1 - r0, c1 - c0], np.uint64)).all(axis=1)
        line = np.ones((r1 - r0, c1 - c0), np.uint8)
        line[off[inside, 0], off[inside, 1]] = 0
        # a 5x5 mask is within 2 % of the exact distance: enough for a corridor of tenths of a metre
        d_centre = cv2.distanceTransform(line, cv2.DIST_L2, cv2.DIST_MASK_5)
        d_centre *= np.float32(res)
        adm = bits.astype(bool)
        within = np.empty(bits.shape, bool)
        for j in range(len(corridors_m)):
            np.less_equal(d_centre, widest[k, j], out=within)
            within &= adm
            bits |= within.view(np.uint8) << np.uint8(1 + j)
        layers.or_window(r0, c0, bits)
    return LaneCorridor(grid=grid, layers=layers.done())
