"""What the master sends each node of the map and the net: the files, to a node on its own machine (which
reads only what it needs: a tiled grid pages in the tiles touched), or what the node needs by value, to a
node elsewhere (the window near the route, the car lanes). No node gets the whole grid by value."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cosim.bus.messages import GridFiles, GridMessage, LaneFiles
from cosim.lane_cache import lane_cache_holds
from cosim.world.grid import OccupancyGrid
from cosim.world.lane_network import LaneNetwork

#: a node started on another machine gets the grid window this far around the checkpoints (guidance: the
#: lanes may go around blocks) or the path (sensors), not the whole map
REMOTE_PLAN_MARGIN_M = 300.0
REMOTE_SENSE_MARGIN_M = 60.0
#: ... and a new window when a replan's checkpoints come closer than this to the edge of the one it holds
REMOTE_REPLAN_INSET_M = 150.0


def window_holds(bounds_xy_m: tuple[float, float, float, float], xy: np.ndarray, inset_m: float) -> bool:
    """Do all points lie inside the window ``bounds_xy_m`` (xmin, ymin, xmax, ymax), ``inset_m`` from its edges?"""
    xy = np.asarray(xy, float).reshape(-1, 2)
    x0, y0, x1, y1 = bounds_xy_m
    return bool(np.all((xy[:, 0] >= x0 + inset_m) & (xy[:, 0] <= x1 - inset_m)
                       & (xy[:, 1] >= y0 + inset_m) & (xy[:, 1] <= y1 - inset_m)))


@dataclass
class NodeInputs:
    """The map and lanes of one run, and which nodes run where: ``external`` nodes are served by hand and
    may be on another machine; with ``in_process``, every node shares the master's objects."""

    grid: OccupancyGrid
    map_dir: Path
    net_file: Path | None
    lanes: LaneNetwork | None
    external: frozenset[str]
    in_process: bool
    #: (xmin, ymin, xmax, ymax) of the map window a guidance node elsewhere holds (None: it reads the map)
    guidance_window_m: tuple[float, float, float, float] | None = None

    def elsewhere(self, node: str) -> bool:
        return not self.in_process and node in self.external

    def grid_for(self, node: str, near_xy: np.ndarray, margin_m: float) -> GridMessage | GridFiles:
        """A node started here opens the map's files; one started elsewhere gets the window near ``near_xy``."""
        if self.elsewhere(node):
            window = GridMessage.from_grid(self.grid.around(near_xy, margin_m))
            if node == "guidance":
                self.guidance_window_m = window.to_grid().bounds_xy_m
            return window
        return GridFiles(str(self.map_dir.resolve()))

    def lanes_for_guidance(self) -> LaneNetwork | LaneFiles | None:
        """A guidance node started here reads the lanes from the lane cache (a few MB the master need not
        encode, seal and send before SUMO loads); one elsewhere, or in this process, gets them by value."""
        if self.lanes is None or self.in_process or self.elsewhere("guidance") or not lane_cache_holds(self.net_file):
            return self.lanes
        return LaneFiles(str(Path(self.net_file).resolve()))

    def guidance_window_for_replan(self, checkpoints_xy: np.ndarray) -> GridMessage | None:
        """The window a guidance node elsewhere needs for a replan through ``checkpoints_xy`` (a kidnapped
        car, a detour), or None when the one it holds will do (or it reads the map itself)."""
        if self.guidance_window_m is None or window_holds(self.guidance_window_m, checkpoints_xy,
                                                          REMOTE_REPLAN_INSET_M):
            return None
        return self.grid_for("guidance", checkpoints_xy, REMOTE_PLAN_MARGIN_M)
