"""Traffic: the SUMO bridge (libsumo): lights, persons, other vehicles, the ego car."""

from cosim.traffic.bridge import SumoBridge, SumoError

__all__ = ["SumoBridge", "SumoError"]
