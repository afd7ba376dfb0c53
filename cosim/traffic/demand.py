"""Traffic demand and scripted pedestrians: pure, seeded, no SUMO calls.

- :class:`PoissonArrivals` draws departure times of a rate per hour from a numpy Generator.
- :func:`crossing_walks` lists, for each pedestrian crossing of a net, the sidewalk edge before it
  and after it, so a person walking that pair of edges crosses the road there.
- :class:`ScriptedPedestrian` is the seed's user pedestrian (event E4): it walks ``distance_m`` in
  ``duration_s`` from ``start`` along ``heading_deg`` (CCW from +x, world frame), starting at
  ``start_time_s``, and is gone afterwards.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cosim.scenario import PedestrianEvent


class PoissonArrivals:
    """Departure times of a Poisson process of ``per_hour`` arrivals, drawn lazily from ``rng``."""

    def __init__(self, per_hour: float, rng: np.random.Generator, start_s: float = 0.0):
        self.rate_per_s = float(per_hour) / 3600.0
        self.rng = rng
        self.next_s = start_s + self._gap() if self.rate_per_s > 0 else math.inf

    def _gap(self) -> float:
        return float(self.rng.exponential(1.0 / self.rate_per_s))

    def due(self, until_s: float) -> int:
        """How many arrivals fall at or before ``until_s`` (and advance past them)."""
        n = 0
        while self.next_s <= until_s:
            n += 1
            self.next_s += self._gap()
        return n


@dataclass(frozen=True)
class CrossingWalk:
    crossing_id: str
    from_edge: str
    from_length_m: float
    to_edge: str
    to_length_m: float


def crossing_walks(net) -> list[CrossingWalk]:
    """(sidewalk before, sidewalk after) for each crossing of a sumolib net, in a stable order."""
    walks: list[CrossingWalk] = []
    for e in sorted(net.getEdges(withInternal=True), key=lambda e: e.getID()):
        if e.getFunction() != "crossing":
            continue
        before = [w for w in e.getIncoming() if w.getFunction() == "walkingarea"]
        after = [w for w in e.getOutgoing() if w.getFunction() == "walkingarea"]
        if not before or not after:
            continue
        src = sorted((x for x in before[0].getIncoming() if not x.getFunction()), key=lambda x: x.getID())
        dst = sorted((x for x in after[0].getOutgoing() if not x.getFunction()), key=lambda x: x.getID())
        if src and dst:
            walks.append(CrossingWalk(e.getID(), src[0].getID(), src[0].getLength(),
                                      dst[0].getID(), dst[0].getLength()))
    return walks


@dataclass
class ScriptedPedestrian:
    """A scripted walker: straight line at constant speed during [start_time_s, start_time_s + duration_s]."""

    person_id: str
    start_xy_m: tuple[float, float]
    heading_rad: float
    start_time_s: float
    duration_s: float
    distance_m: float

    @classmethod
    def from_event(cls, person_id: str, ev: PedestrianEvent) -> "ScriptedPedestrian":
        return cls(person_id, (float(ev.start[0]), float(ev.start[1])), ev.heading_rad,
                   float(ev.start_time_s), float(ev.duration_s), float(ev.distance_m))

    @property
    def speed_mps(self) -> float:
        return self.distance_m / self.duration_s

    @property
    def end_time_s(self) -> float:
        return self.start_time_s + self.duration_s

    def active(self, t_s: float, eps: float = 1e-9) -> bool:
        return self.start_time_s - eps <= t_s <= self.end_time_s + eps

    def position(self, t_s: float) -> tuple[float, float]:
        """Where the walker is at ``t_s`` (clamped to its walk)."""
        f = min(max(t_s - self.start_time_s, 0.0), self.duration_s) * self.speed_mps
        return (self.start_xy_m[0] + f * math.cos(self.heading_rad),
                self.start_xy_m[1] + f * math.sin(self.heading_rad))
