"""Typed, versioned messages of the bus: the envelope and each node's inputs and outputs.

Every message crossing a transport is an :class:`Envelope` carrying the run id,
the tick and a per-call sequence number, so stale or foreign replies can be
recognised and dropped. Payloads are registered dataclasses (see ``codec``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cosim.bus.codec import register_lazy, register_type
from cosim.world.grid import OccupancyGrid, Zone
from cosim.world.lane_network import LaneNetwork
from cosim.world.state import (ControlCommand, Estimate, EventFlags, JunctionFoe, LinkFacts, ReferencePath,
                               TrafficSnapshot, VehicleState)

#: Version of the envelope protocol; a node of another version refuses to serve.
PROTOCOL_VERSION = 1

# Envelope kinds
PING = "ping"        # master -> any node of that name: who is there?
PONG = "pong"        # node -> master: here I am (instance id, busy or free)
SETUP = "setup"      # master -> node instance: bind to a run and set up the part
STEP = "step"        # master -> node: one tick
CALL = "call"        # master -> node: an extra operation (e.g. replace the path)
CLOSE = "close"      # master -> node: the run is over
REPLY = "reply"      # node -> master: the answer to setup/step/call/close
ERROR = "error"      # node -> master: the call raised

#: the parts' own types that travel in messages (navigation may not import the bus, so they are registered here)
for _cls in (LaneNetwork, VehicleState, ReferencePath, TrafficSnapshot, EventFlags, Estimate, ControlCommand, Zone,
             LinkFacts, JunctionFoe):
    register_type(_cls)
#: ... and the types of navigation and control by name: a node imports only the part it runs
for _module, _name in (("cosim.navigation.readings", "SensorReadings"), ("cosim.navigation.readings", "CameraDetection"),
                       ("cosim.navigation.readings", "LidarReturns"), ("cosim.control.controller", "ControllerState")):
    register_lazy(_module, _name)


@register_type
@dataclass
class Envelope:
    """One bus message. ``instance`` addresses one node process ('' = every node of that name)."""

    SCHEMA_VERSION = 1

    kind: str
    node: str
    run_id: str = ""
    tick: int = -1
    seq: int = 0
    instance: str = ""
    op: str = ""
    payload: Any = None
    protocol: int = PROTOCOL_VERSION


@register_type
@dataclass
class Ping:
    """The master's discovery call. ``secret_file``: where the run's bus secret is (a hint for hand-started
    nodes that follow a folder of runs; the ping itself is sealed with that secret)."""

    SCHEMA_VERSION = 1

    secret_file: str = ""


@register_type
@dataclass
class Pong:
    """A node's answer to a ping."""

    SCHEMA_VERSION = 1

    instance: str
    busy_with_run: str = ""   # run id the node is bound to, '' when free
    pid: int = 0
    host: str = ""


@register_type
@dataclass
class NodeFailure:
    """What a node's exception looked like (sent instead of a reply)."""

    SCHEMA_VERSION = 1

    error_type: str
    message: str
    #: the CosimError exit code when the error is a user-facing one, else 0
    exit_code: int = 0


@register_type
@dataclass
class GridMessage:
    """An occupancy grid by value, so a node on another machine needs no map files."""

    SCHEMA_VERSION = 1

    codes: np.ndarray
    resolution_m: float
    origin_xy_m: tuple
    name: str = ""
    zones: list = field(default_factory=list)
    zone_index: np.ndarray | None = None
    georeference: dict | None = None

    @classmethod
    def from_grid(cls, grid: OccupancyGrid) -> "GridMessage":
        return cls(codes=grid.codes, resolution_m=grid.resolution_m, origin_xy_m=tuple(grid.origin_xy_m),
                   name=grid.name, zones=list(grid.zones), zone_index=grid.zone_index,
                   georeference=grid.georeference)

    def to_grid(self) -> OccupancyGrid:
        return OccupancyGrid(codes=self.codes, resolution_m=self.resolution_m, origin_xy_m=tuple(self.origin_xy_m),
                             name=self.name, zones=list(self.zones), zone_index=self.zone_index,
                             georeference=self.georeference)


@register_type
@dataclass
class GridFiles:
    """Where the map's grid is on disk, for a node on the master's machine: it opens the grid itself and
    reads only the windows it needs (a tiled grid pages in only the tiles touched)."""

    SCHEMA_VERSION = 1

    map_dir: str

    def to_grid(self) -> OccupancyGrid:
        from cosim.world.grid import shared_grid

        return shared_grid(self.map_dir)


@register_type
@dataclass
class LaneFiles:
    """Where the net is, for a node on the master's machine: it reads the car lanes from the lane cache
    the master has filled (a few MB on a big map that the master then need not encode, seal and send
    before SUMO starts loading)."""

    SCHEMA_VERSION = 1

    net_file: str

    def to_lanes(self) -> LaneNetwork:
        from cosim.lane_cache import cached_lane_network

        return cached_lane_network(self.net_file)


@register_type
@dataclass
class NodeSetup:
    """What every node gets at setup: the scenario (plain data, as run) and, for the nodes that read the
    map, its grid: :class:`GridFiles` (a node on the master's machine) or the window it needs by value
    (:class:`GridMessage`, a node elsewhere); ``None`` for the nodes that never read it.

    ``path`` (sensors, control), ``initial_pose`` (navigation) and ``stp``
    (control) are filled in for the nodes that need them.
    """

    SCHEMA_VERSION = 4  # 2: lanes; 3: grid by path or window, only to the nodes that read it; 4: lanes by path

    scenario: dict
    grid: GridMessage | GridFiles | None
    scenario_dir: str = ""
    path: ReferencePath | None = None
    initial_pose: tuple | None = None
    stp: float | None = None
    #: the map's car lanes, for guidance in lanes mode: where they are cached (a node on the master's
    #: machine) or by value (a node elsewhere needs no net file)
    lanes: LaneNetwork | LaneFiles | None = None


@register_type
@dataclass
class PlanRequest:
    """Guidance input: plan through the checkpoints from a start pose."""

    SCHEMA_VERSION = 2  # 2: blocked_lane_ids

    checkpoints_xy: np.ndarray          # (K, 2), the first one is the start
    start_heading_rad: float
    end_heading_rad: float
    #: lanes mode: lane ids the start may not stay in (a standing leader there): the plan changes to a
    #: neighbouring lane of the start's edge, or fails; [] = none
    blocked_lane_ids: list = field(default_factory=list)


@register_type
@dataclass
class PlanReply:
    """Guidance output."""

    SCHEMA_VERSION = 2  # 2: route_edges

    path: ReferencePath
    metrics: dict
    warnings: list = field(default_factory=list)
    checkpoints_skipped: list = field(default_factory=list)
    #: lanes mode: the net's edges the path drives, in order (the ego's SUMO route); [] in grid modes
    route_edges: list = field(default_factory=list)


@register_type
@dataclass
class SensorsInput:
    """Sensors input for one tick: the true state and what SUMO shows."""

    SCHEMA_VERSION = 1

    true_state: VehicleState
    snapshot: TrafficSnapshot


@register_type
@dataclass
class ControlInput:
    """Control input for one tick."""

    SCHEMA_VERSION = 1

    time_s: float
    estimate: Estimate
    flags: EventFlags
    v_mps: float
    phi_rad: float
    mu: float


@register_type
@dataclass
class PathUpdate:
    """A new reference path (after a replan) for the nodes that follow it."""

    SCHEMA_VERSION = 1

    path: ReferencePath


@register_type
@dataclass
class PoseReset:
    """Re-initialise a node's notion of the pose (navigation after a replan from the estimate)."""

    SCHEMA_VERSION = 1

    x: float
    y: float
    theta: float
