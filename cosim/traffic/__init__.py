"""Traffic: the SUMO bridge (libsumo): lights, persons, other vehicles, the ego car."""

from cosim.traffic.bridge import SumoBridge, SumoError, require_display

__all__ = ["SumoBridge", "SumoError", "require_display"]
