"""Control: avatar follower, Stanley, pure pursuit, speed law and traffic rules. Pure; imports only world.

    ctrl = make_controller(scenario, path, stp)        # scenario.controller.kind
    cmd = ctrl.step(time_s, estimate, flags, v_mps, phi_rad, mu)
    tuning = tune_stp(path, scenario)                  # the seed's stp search
"""

from cosim.control.controller import (ControlError, Controller, ControllerState, control_params,
                                      make_controller)
from cosim.control.kinematic import KinematicCar
from cosim.control.rules import RuleParams, SpeedLimit, TrafficRules
from cosim.control.tuning import StpTrial, StpTuning, path_hash, seed_candidates, tune_stp, tuning_key

__all__ = [
    "ControlError", "Controller", "ControllerState", "KinematicCar", "RuleParams", "SpeedLimit",
    "StpTrial", "StpTuning", "TrafficRules", "control_params", "make_controller", "path_hash",
    "seed_candidates", "tune_stp", "tuning_key",
]
