"""Default planner lattice: planner nodes on the grid, heading set, per-edge collision check.

Nodes sit on every ``gap``-th grid cell (0-based cell ``(k*gap, j*gap)``).
Headings are counter-clockwise from +x (east) in the world frame; with 16
headings the odd ones are knight moves (26.6 deg, 63.4 deg, ...). An edge is
usable only when every cell its straight segment crosses is admissible, so the
polyline the search returns never touches a forbidden cell.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: (d_row, d_col) per heading index, 8 headings: E, NE, N, NW, W, SW, S, SE
MOVES_8 = np.array([(0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1), (1, 0), (1, 1)], dtype=np.int64)
#: 16 headings: the 8 above interleaved with knight moves
MOVES_16 = np.array([(0, 1), (-1, 2), (-1, 1), (-2, 1), (-1, 0), (-2, -1), (-1, -1), (-1, -2),
                     (0, -1), (1, -2), (1, -1), (2, -1), (1, 0), (2, 1), (1, 1), (1, 2)], dtype=np.int64)



def grid_gap_px(resolution_m: float) -> int:
    """Seed G3: planner node spacing ``floor(1/s)`` px (at least 1)."""
    return max(1, int(math.floor(1.0 / resolution_m)))


@dataclass
class Lattice:
    """Planner nodes over a grid plus what the search core needs per node and heading."""

    gap: int                 # cells between nodes
    offset: tuple[int, int]  # cell (row, col) of node 0
    rows: int
    cols: int
    moves: np.ndarray        # (H, 2) node steps
    move_len: np.ndarray     # (H,) in node spacings
    move_angle: np.ndarray   # (H,) world heading, rad
    max_turn: int            # heading steps allowed per move (45 deg)
    node_admissible: np.ndarray  # (rows, cols) bool
    weight: np.ndarray       # (rows, cols) cost weight w at the node cell
    mark: np.ndarray         # (rows, cols) road-mark speed weight
    edge_ok: np.ndarray      # (rows*cols, H) bool

    @property
    def headings(self) -> int:
        return int(self.moves.shape[0])

    def node_cell(self, node: np.ndarray) -> np.ndarray:
        """Node index (...) -> grid cell (row, col) (..., 2)."""
        node = np.asarray(node)
        return np.stack([(node // self.cols) * self.gap + self.offset[0],
                         (node % self.cols) * self.gap + self.offset[1]], axis=-1)

    def nearest_heading(self, heading_rad: float) -> int:
        """Heading index whose move direction is closest to ``heading_rad``."""
        d = np.abs(np.angle(np.exp(1j * (self.move_angle - heading_rad))))
        return int(np.argmin(d))


def heading_moves(headings: int) -> np.ndarray:
    if headings == 8:
        return MOVES_8
    if headings == 16:
        return MOVES_16
    raise ValueError(f"planner headings must be 8 or 16, got {headings}")


def build_lattice(admissible: np.ndarray, weight, mark: np.ndarray, gap: int, headings: int,
                  offset: tuple[int, int] = (0, 0)) -> Lattice:
    """Sub-sample the layers at the node cells and check every edge's segment against ``admissible``.

    ``weight`` is a full-resolution array or a callable ``(rows, cols) -> array``
    of the node cells (slices); ``mark`` likewise (array). ``offset``
    (0 <= offset < gap) is the cell of node 0, so the lattice can be aligned
    with the start of the route.
    """
    moves = heading_moves(headings)
    h_px, w_px = admissible.shape
    o_r, o_c = int(offset[0]) % gap, int(offset[1]) % gap
    rows = (h_px - 1 - o_r) // gap + 1
    cols = (w_px - 1 - o_c) // gap + 1
    node_adm = np.ascontiguousarray(admissible[o_r::gap, o_c::gap][:rows, :cols])
    margin = 2 * gap + 1
    pad = np.zeros((h_px + 2 * margin + gap * 2, w_px + 2 * margin + gap * 2), dtype=bool)
    pad[margin:margin + h_px, margin:margin + w_px] = admissible
    edge_ok = np.empty((rows, cols, len(moves)), dtype=bool)
    for h, (dr, dc) in enumerate(moves):
        span = max(abs(dr), abs(dc)) * gap
        t = np.linspace(0.0, 1.0, 4 * span + 1)
        offs = np.unique(np.stack([np.rint(t * dr * gap), np.rint(t * dc * gap)], axis=1).astype(int), axis=0)
        ok = node_adm.copy()
        for oy, ox in offs:
            sl = pad[margin + o_r + oy::gap, margin + o_c + ox::gap][:rows, :cols]
            ok &= sl
        edge_ok[:, :, h] = ok
    move_len = np.hypot(moves[:, 0], moves[:, 1]).astype(float)
    move_angle = np.arctan2(-moves[:, 0], moves[:, 1]).astype(float)
    return Lattice(gap=gap, offset=(o_r, o_c), rows=rows, cols=cols, moves=moves, move_len=move_len, move_angle=move_angle,
                   max_turn=headings // 8, node_admissible=node_adm,
                   weight=np.ascontiguousarray(_at(weight, o_r, o_c, gap)[:rows, :cols], dtype=np.float64),
                   mark=np.ascontiguousarray(_at(mark, o_r, o_c, gap)[:rows, :cols], dtype=np.float64),
                   edge_ok=edge_ok.reshape(rows * cols, len(moves)))


def _at(layer, o_r: int, o_c: int, gap: int) -> np.ndarray:
    sl = (slice(o_r, None, gap), slice(o_c, None, gap))
    return layer(*sl) if callable(layer) else layer[sl]


def segment_admissible(admissible: np.ndarray, a_rc: np.ndarray, b_rc: np.ndarray) -> bool:
    """True when the straight segment between two fractional cells stays on admissible cells."""
    n = int(math.ceil(4 * max(abs(b_rc[0] - a_rc[0]), abs(b_rc[1] - a_rc[1])))) + 1
    t = np.linspace(0.0, 1.0, n)[:, None]
    return bool(cells_admissible(admissible, a_rc[None, :] * (1 - t) + b_rc[None, :] * t).all())


def cells_admissible(admissible: np.ndarray, rc: np.ndarray) -> np.ndarray:
    """Admissibility at fractional cells (N, 2) (nearest cell); off-grid is not admissible."""
    idx = np.floor(np.asarray(rc) + 0.5).astype(np.int64)
    h, w = admissible.shape
    inside = (idx[:, 0] >= 0) & (idx[:, 0] < h) & (idx[:, 1] >= 0) & (idx[:, 1] < w)
    out = np.zeros(len(idx), dtype=bool)
    out[inside] = admissible[idx[inside, 0], idx[inside, 1]]
    return out
