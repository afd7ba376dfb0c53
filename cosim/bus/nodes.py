"""The run's nodes: guidance, sensors, navigation and control, each a thin wrapper over its part.

The parts are imported at set-up, so a part that is missing or broken fails
the run with :class:`MissingPartError` naming it, never a fake run. Every
node receives a :class:`NodeSetup` (scenario as plain data + grid by value),
so it can run on another machine without the project's map files.
"""

from __future__ import annotations

import importlib
from typing import Any

import numpy as np

from cosim.bus.codec import register_type
from cosim.bus.messages import ControlInput, NodeSetup, PathUpdate, PlanReply, PlanRequest, PoseReset, SensorsInput
from cosim.bus.node import Node, register_node
from cosim.errors import CosimError, MissingPartError


def import_part(part: str, module: str):
    """Import a part's module; a clear MissingPartError when it is absent or broken."""
    try:
        return importlib.import_module(module)
    except ImportError as e:
        raise MissingPartError(f"the {part} part is missing or broken ({module}: {e}); "
                               "the run needs guidance, navigation, control, vehicle and traffic") from None


def register_part_types() -> None:
    """Dataclasses of the parts that travel in node replies (sensor readings)."""
    nav = import_part("navigation", "cosim.navigation")
    for cls in (nav.SensorReadings, nav.CameraDetection, nav.LidarReturns):
        register_type(cls)


def scenario_of(setup: NodeSetup):
    from cosim.scenario import scenario_from_dict

    sc = scenario_from_dict(setup.scenario, where="<scenario sent by the master>")
    if setup.scenario_dir:
        import dataclasses
        sc = dataclasses.replace(sc, source_path=str(setup.scenario_dir) + "/scenario.toml")
    return sc


class GuidanceNode(Node):
    """Plans (and replans) the reference path on the grid."""

    name = "guidance"

    def setup(self, config: NodeSetup) -> Any:
        self._guidance = import_part("guidance", "cosim.guidance")
        self.scenario = scenario_of(config)
        self.grid = config.grid.to_grid()
        return None

    def step(self, tick: int, inputs: PlanRequest) -> PlanReply:
        res = self._guidance.plan_route(self.grid, np.asarray(inputs.checkpoints_xy, float),
                                        float(inputs.start_heading_rad), float(inputs.end_heading_rad),
                                        self.scenario.planner, self.scenario.vehicle)
        return PlanReply(path=res.path, metrics=res.metrics.to_json(), warnings=[str(w) for w in res.warnings],
                         checkpoints_skipped=[int(i) for i in res.checkpoints_skipped])


class SensorsNode(Node):
    """Every sensor of the car, read from the true state and SUMO's snapshot."""

    name = "sensors"

    def setup(self, config: NodeSetup) -> Any:
        nav = import_part("navigation", "cosim.navigation")
        register_part_types()
        self.suite = nav.SensorSuite(config.grid.to_grid(), scenario_of(config), path=config.path)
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
        nav = import_part("navigation", "cosim.navigation")
        register_part_types()
        if config.initial_pose is None:
            raise CosimError("navigation node: setup needs initial_pose")
        self.estimator = nav.make_estimator(scenario_of(config), initial_pose=tuple(config.initial_pose),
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
        ctl = import_part("control", "cosim.control")
        if config.path is None:
            raise CosimError("control node: setup needs the reference path")
        self.controller = ctl.make_controller(scenario_of(config), config.path, config.stp)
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


for _cls in (GuidanceNode, SensorsNode, NavigationNode, ControlNode):
    register_node(_cls.name, _cls)
