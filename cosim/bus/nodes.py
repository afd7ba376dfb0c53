"""The run's nodes: guidance, sensors, navigation and control, each a thin wrapper over its part.

Every node receives a :class:`NodeSetup`: the scenario as plain data and, for
guidance and the sensors (the nodes that read the map), where the grid is
(a node on the master's machine) or the window of it they need by value (a node
elsewhere, which then needs no map files).
:data:`BUILTIN_NODES` is the one table of the nodes by name; a
``package.module:Class`` spec names a node of the user's own code instead.
"""

from __future__ import annotations

import importlib
import os
import threading
from typing import TYPE_CHECKING, Any

import numpy as np

from cosim.bus.messages import (ControlInput, GridMessage, LaneFiles, NodeSetup, PathUpdate, PlanReply, PlanRequest,
                                PoseReset, SensorsInput)
from cosim.bus.node import EchoNode, Node
from cosim.errors import CosimError

if TYPE_CHECKING:
    from cosim.scenario import Scenario

# Each node imports its part when it is set up (not here): a node process loads the part it runs and
# not the other three (numba, scipy.stats, sumolib are tens of MB each).


def grid_of(setup: NodeSetup, node: str):
    """The grid (or the window of it) the master sent this node."""
    if setup.grid is None:
        raise CosimError(f"{node} node: setup needs the map's grid")
    return setup.grid.to_grid()


def scenario_of(setup: NodeSetup) -> Scenario:
    """The scenario the master sent (its folder, for paths relative to it, is ``setup.scenario_dir``)."""
    from cosim.scenario import scenario_from_dict  # at set-up: a node answers discovery before it loads pydantic

    return scenario_from_dict(setup.scenario, where="<scenario sent by the master>")


class GuidanceNode(Node):
    """Plans (and replans) the reference path: on the net's lanes when the master sent them, else on the grid."""

    name = "guidance"

    def setup(self, config: NodeSetup) -> Any:
        from cosim.guidance import plan_route

        self._plan_route = plan_route
        self.scenario = scenario_of(config)
        self.grid = grid_of(config, self.name)
        self.lanes = config.lanes.to_lanes() if isinstance(config.lanes, LaneFiles) else config.lanes
        return None

    def step(self, tick: int, inputs: PlanRequest) -> PlanReply:
        res = self._plan_route(self.grid, np.asarray(inputs.checkpoints_xy, float),
                                        float(inputs.start_heading_rad), float(inputs.end_heading_rad),
                                        self.scenario.planner, self.scenario.vehicle, lanes=self.lanes,
                                        blocked_lane_ids=tuple(inputs.blocked_lane_ids))
        return PlanReply(path=res.path, metrics=res.metrics.to_json(), warnings=[str(w) for w in res.warnings],
                         checkpoints_skipped=[int(i) for i in res.checkpoints_skipped],
                         route_edges=[str(e) for e in res.extras.get("edges", [])])

    def call(self, op: str, payload: Any) -> Any:
        if op == "replace_grid" and isinstance(payload, GridMessage):
            # a node elsewhere holds a window of the map: a replan beyond it comes with the window it needs
            self.grid = payload.to_grid()
            return None
        return super().call(op, payload)


class SensorsNode(Node):
    """Every sensor of the car, read from the true state and SUMO's snapshot."""

    name = "sensors"

    def setup(self, config: NodeSetup) -> Any:
        from cosim.navigation.suite import SensorSuite

        self.suite = SensorSuite(grid_of(config, self.name), scenario_of(config), path=config.path)
        return None

    def step(self, tick: int, inputs: SensorsInput):
        return self.suite.measure(tick, inputs.true_state, inputs.snapshot)

    def call(self, op: str, payload: Any) -> Any:
        if op == "replace_path":
            self.suite.set_path(payload.path)
            return None
        return super().call(op, payload)


class NavigationNode(Node):
    """State estimation (EKF/UKF) and the energy-based speed cap."""

    name = "navigation"

    def setup(self, config: NodeSetup) -> Any:
        if config.initial_pose is None:
            raise CosimError("navigation node: setup needs initial_pose")
        from cosim.navigation.estimator import make_estimator

        self.estimator = make_estimator(scenario_of(config), initial_pose=tuple(config.initial_pose),
                                            path=config.path)
        return None

    def step(self, tick: int, inputs):
        return self.estimator.step(inputs)

    def call(self, op: str, payload: Any) -> Any:
        if op == "replace_path":
            self.estimator.set_path(payload.path)
            return None
        if op == "reset_pose" and isinstance(payload, PoseReset):
            self.estimator.reset_pose(payload.x, payload.y, payload.theta)
            return None
        return super().call(op, payload)


class ControlNode(Node):
    """Path following, speed law and traffic rules."""

    name = "control"

    def setup(self, config: NodeSetup) -> Any:
        if config.path is None:
            raise CosimError("control node: setup needs the reference path")
        from cosim.control import make_controller

        self.controller = make_controller(scenario_of(config), config.path, config.stp)
        return None

    def step(self, tick: int, inputs: ControlInput):
        return self.controller.step(inputs.time_s, inputs.estimate, inputs.flags, inputs.v_mps, inputs.phi_rad,
                                    inputs.mu)

    def call(self, op: str, payload: Any) -> Any:
        if op == "replace_path" and isinstance(payload, PathUpdate):
            self.controller.replace_path(payload.path)
            return None
        if op == "state":
            return self.controller.state
        return super().call(op, payload)


#: what each built-in node imports at set-up or at its first step (see :func:`preload_part`): guidance's
#: routing net is a sumolib one (sumolib.net brings pyproj and lxml: ~0.6 s)
PART_MODULES: dict[str, tuple[str, ...]] = {
    "guidance": ("cosim.scenario", "cosim.guidance", "sumolib.net"),
    "sensors": ("cosim.scenario", "cosim.navigation.suite",),
    "navigation": ("cosim.scenario", "cosim.navigation.estimator",), "control": ("cosim.scenario", "cosim.control",)}
#: the node the master puts to work first (its plan runs while SUMO loads its net); the others' parts load
#: at :data:`LATER_PARTS_NICE`, so on a machine of few cores SUMO's load and that plan get the cores first
FIRST_PART = "guidance"
LATER_PARTS_NICE = 10


def lower_thread_priority(nice: int = LATER_PARTS_NICE) -> None:
    """Raise the calling thread's nice value (Linux keeps one per thread); no-op where that is not possible."""
    try:
        os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), nice)
    except (AttributeError, OSError):
        pass


def warm_numba() -> None:
    """numba's CPU target, set up as its first compiled call would (~0.3-0.8 s and ~40 MB, once a process):
    a part's first step, or its set-up, then loads its kernels from the cache without this."""
    import sys

    if "numba" not in sys.modules:
        return
    from numba.core.compiler_lock import global_compiler_lock
    from numba.core.registry import cpu_target

    with global_compiler_lock:  # a compiled call in the node's own thread may be setting it up too
        cpu_target.target_context.refresh()


def preload_part(name: str):
    """Import a built-in node's part (and set up numba's target when it uses numba) in a background thread
    (a node process does it at start, so the work overlaps the master's set-up instead of adding to it);
    the thread, or None for other nodes."""
    modules = PART_MODULES.get(name)
    if not modules:
        return None

    def load() -> None:
        if name != FIRST_PART:
            lower_thread_priority()
        for module in modules:
            try:
                importlib.import_module(module)
            except Exception:  # noqa: BLE001 - the node's set-up imports it again and reports the error
                return
        try:
            warm_numba()
        except Exception:  # noqa: BLE001 - the first compiled call does it again
            pass

    thread = threading.Thread(target=load, name=f"preload-{name}", daemon=True)
    thread.start()
    return thread


#: The built-in nodes by name.
BUILTIN_NODES: dict[str, type[Node]] = {
    cls.name: cls for cls in (EchoNode, GuidanceNode, SensorsNode, NavigationNode, ControlNode)}


def make_node(name: str) -> Node:
    """A fresh node by built-in name or ``module:Class`` spec (a node of the user's own code)."""
    if name in BUILTIN_NODES:
        return BUILTIN_NODES[name]()
    if ":" in name:
        module_name, _, attr = name.partition(":")
        try:
            factory = getattr(importlib.import_module(module_name), attr)
        except (ImportError, AttributeError) as e:
            raise CosimError(f"node {name!r}: cannot load {attr} from {module_name} ({e})") from None
        node = factory()
        if not isinstance(node, Node):
            raise CosimError(f"node {name!r}: {attr} is not a cosim.bus.node.Node")
        return node
    known = ", ".join(sorted(BUILTIN_NODES))
    raise CosimError(f"unknown node {name!r}: choose one of {known} (or give module:Class)")
