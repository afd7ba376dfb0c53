"""The world model: occupancy grid, map sources, shared state types. Imports no other part."""

from cosim.world.codes import Code
from cosim.world.grid import OccupancyGrid

__all__ = ["Code", "OccupancyGrid"]
