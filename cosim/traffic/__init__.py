"""Traffic: the SUMO bridge (libsumo): lights, persons, other vehicles, the ego car."""

from cosim.traffic.bridge import SumoBridge
from cosim.traffic.display import require_display
from cosim.traffic.sumo_command import SumoError

__all__ = ["SumoBridge", "SumoError", "require_display"]
