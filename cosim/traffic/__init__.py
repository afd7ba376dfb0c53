"""Traffic: the SUMO bridge (libsumo): lights, persons, other vehicles, the ego car."""
