"""How good a built net is for driving: a lint report (connectivity, lights, crossings, dead ends)
and how well its car lanes cover a road region (the check of a net built from a drawing).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cosim.world.grid import OccupancyGrid
from cosim.world.net_lanes import car_edges, is_car_lane, largest_component_edges
from cosim.world.net_raster import lane_band


@dataclass
class NetLint:
    """Plausibility figures of a net for driving: connectivity, lights, crossings, dead ends."""

    car_edges: int = 0
    car_length_m: float = 0.0
    #: share (by length) of vehicle edges in the largest strongly connected set
    largest_component_share: float = 0.0
    traffic_lights: int = 0
    signal_links: int = 0
    crossings: int = 0
    #: vehicle edges a car cannot leave (no outgoing vehicle connection, not even a turnaround)
    dead_ends: int = 0
    dead_end_ids: list[str] = field(default_factory=list)
    #: car lanes the import widened (narrower than the car needs), None when the import does not widen
    lanes_widened: int | None = None
    widened_to_m: float = 0.0

    def lines(self) -> list[str]:
        dead = f" ({', '.join(self.dead_end_ids[:8])}{', ...' if len(self.dead_end_ids) > 8 else ''})" \
            if self.dead_end_ids else ""
        return [
            f"vehicle edges: {self.car_edges} ({self.car_length_m:.0f} m)",
            f"largest connected component: {100 * self.largest_component_share:.1f} % of the vehicle lanes' length",
            f"traffic lights: {self.traffic_lights} ({self.signal_links} controlled links)",
            f"crossings: {self.crossings}",
            f"dead ends: {self.dead_ends}{dead}",
        ] + ([f"car lanes widened to {self.widened_to_m:.2f} m (car width + 2 x collision threshold + 0.6 m): "
              f"{self.lanes_widened}"] if self.lanes_widened is not None else [])

    def to_json(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in ("car_edges", "car_length_m", "largest_component_share",
                                              "traffic_lights", "signal_links", "crossings", "dead_ends",
                                              "dead_end_ids", "lanes_widened", "widened_to_m")}


def lint_net(net) -> NetLint:
    """The :class:`NetLint` figures of a net."""
    edges = car_edges(net)
    lint = NetLint(car_edges=len(edges), car_length_m=round(float(sum(e.getLength() for e in edges)), 2))
    if edges:
        big = largest_component_edges(net)
        lint.largest_component_share = round(float(sum(e.getLength() for e in big) / max(lint.car_length_m, 1e-9)), 4)
    tls = net.getTrafficLights()
    lint.traffic_lights = len(tls)
    lint.signal_links = sum(len({c[2] for c in t.getConnections()}) for t in tls)
    lint.crossings = sum(1 for e in net.getEdges(withInternal=True) if e.getFunction() == "crossing")
    for e in edges:
        if not any(is_car_lane(c.getFromLane()) and is_car_lane(c.getToLane())
                   for conns in e.getOutgoing().values() for c in conns):
            lint.dead_end_ids.append(e.getID())
    lint.dead_ends = len(lint.dead_end_ids)
    return lint


def lane_coverage(grid: OccupancyGrid, net, road_mask: np.ndarray | None = None,
                  reach_lane_widths: float = 1.0) -> float:
    """Share of road cells lying within ``reach_lane_widths`` lane widths of some vehicle lane's centre line.

    ``road_mask`` defaults to the grid's drivable cells. The check that a net built from a drawing
    covers the drawn roads; ``reach_lane_widths=0.5`` is the stricter "on a lane's surface" figure.
    """
    mask = grid.drivable() if road_mask is None else np.asarray(road_mask, bool)
    n_road = int(mask.sum())
    if n_road == 0:
        return 0.0
    band = lane_band(grid, net, reach_lane_widths)
    return float(band[mask].sum() / n_road)


def lanes_on_road(grid: OccupancyGrid, net, road_mask: np.ndarray | None = None) -> float:
    """Share of the car lanes' surface lying on road cells: the converse check (lanes off the drawn road)."""
    mask = grid.drivable() if road_mask is None else np.asarray(road_mask, bool)
    band = lane_band(grid, net, 0.5)
    n = int(band.sum())
    return float(mask[band].sum() / n) if n else 0.0
