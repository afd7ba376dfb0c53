"""What a run knows besides its log: the record the loop fills as it goes and the summary reads.

Defined here, below the loop, so the report never imports the master: the
master (cosim/master.py) owns one :class:`RunRecord` per run and writes into
it; report/summary.py turns it and log.csv into summary.json. Every field has
a value from the start, so a run that fails early still has a summary.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cosim.scenario import Scenario
from cosim.world.lane_network import LaneNetwork
from cosim.world.state import ReferencePath, VehicleState


@dataclass
class RunRecord:
    """One run's figures that are not in log.csv (filled by the loop, read by report.summary)."""

    scenario: Scenario
    out_dir: Path
    dt_s: float
    #: versions of what shapes the numbers (run identity's package_versions)
    versions: dict[str, str]
    run_id: str = ""
    #: the run id plus a random suffix: how the bus tells two runs of one scenario apart
    bus_run_id: str = ""
    #: the stp the controller got and where it came from (scenario, cache, tuned)
    stp: dict[str, Any] = field(default_factory=dict)
    #: the first plan's figures (DESIGN's plan keys)
    plan_metrics: dict[str, Any] = field(default_factory=dict)
    #: (first tick, path) of each path in force: the plan before tick 0, then every replan's
    paths: list[tuple[int, ReferencePath]] = field(default_factory=list)
    initial_energy_J: float = 0.0
    #: the true state after the last FMU step (the log holds the state each tick starts from)
    final_state: VehicleState | None = None
    end_reason: str = "running"
    error: str | None = None
    replans: list[dict[str, Any]] = field(default_factory=list)
    events: list[dict[str, Any]] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    #: seconds each component of each tick took, by component name (the loop's COMPONENTS)
    timings: dict[str, list[float]] = field(default_factory=dict)
    setup_wall_s: float = 0.0
    loop_wall_s: float = 0.0
    #: the transport's kind, description and message counters, taken when the run is over
    transport_kind: str = ""
    transport_detail: dict[str, Any] = field(default_factory=dict)
    bus_counters: dict[str, Any] = field(default_factory=dict)
    #: the map's car lanes (maps with a SUMO net), for the lane offset
    lanes: LaneNetwork | None = None
    #: one entry per contact episode: tick, time_s, kind (road_edge, vehicle, person), other_id (SUMO id),
    #: x_m, y_m, speed_mps (the true pose and speed at the episode's first tick)
    contacts: list[dict[str, Any]] = field(default_factory=list)
