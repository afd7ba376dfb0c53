"""The dynamic layer: persons (code 5) and other vehicles' footprints painted over the static grid."""

from __future__ import annotations

import cv2
import numpy as np

from cosim.world.codes import Code
from cosim.world.grid import OccupancyGrid
from cosim.world.state import TrafficSnapshot

#: Radius painted around a person's position (a body, not the seed's single pixel).
PERSON_RADIUS_M = 0.3


def paint_dynamic_layer(grid: OccupancyGrid, snapshot: TrafficSnapshot, out: np.ndarray | None = None,
                        person_radius_m: float = PERSON_RADIUS_M, vehicle_code: int = Code.OFF_ROAD) -> np.ndarray:
    """Static codes with persons as code 5 and vehicle footprints as ``vehicle_code`` (an obstacle).

    ``out`` (same shape as the grid, uint8) is reused when given, so the hot loop allocates nothing.
    """
    if out is None:
        out = np.array(grid.codes, dtype=np.uint8)   # a copy (of a tiled grid too: reads it whole)
    else:
        np.copyto(out, grid.codes)
    if len(snapshot.vehicle_footprints):
        rc = grid.world_to_cell_float(snapshot.vehicle_footprints)  # (V, 4, 2) row, col
        pts = np.round(rc[..., ::-1]).astype(np.int32)  # cv2 wants (x=col, y=row)
        cv2.fillPoly(out, list(pts), int(vehicle_code))
    if len(snapshot.persons_xy):
        rc = grid.world_to_cell(snapshot.persons_xy)
        radius_px = max(0, int(round(person_radius_m / grid.resolution_m)))
        for r, c in rc:
            if -radius_px <= r < grid.height + radius_px and -radius_px <= c < grid.width + radius_px:
                cv2.circle(out, (int(c), int(r)), radius_px, int(Code.PERSON), thickness=-1)
    return out
