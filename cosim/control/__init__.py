"""Control: avatar follower, Stanley, pure pursuit, speed law and traffic rules. Pure; imports only world.

    ctrl = make_controller(scenario, path, stp)        # scenario.controller.kind
    cmd = ctrl.step(time_s, estimate, flags, v_mps, phi_rad, mu)
    ctrl.state                                         # ControllerState, for the log
    ctrl.replace_path(new_path)                        # after a replan ("auto": its own look-ahead)
    tuning = tune_stp(path, scenario)                  # the seed's stp search; cache by tuning_key()

Event-flag distances are read as metres from the car's front (the sensor
origin, L + front overhang ahead of the rear axle) to the near edge of the
zone or to the person; a zone the front is already in has distance 0.

Where this departs from the seed (../shared/reference/seed-algorithms.md C, X):
- ideal heading atan2(dy, dx), not atan2(dy/v, dx/v) (quantised after a stop);
- wheel law atan(L*dtheta/(0.75*d_avatar)) ("distance", no offset on circles)
  instead of atan(L*dtheta/v) ("speed", still selectable);
- the avatar keeps at least a 0.5 s lead at the car's speed (short look-aheads
  were unstable at 20 km/h);
- path complexity averages wrapped heading differences (no +-pi artefact);
- speed tiers judge the wheel angle the path needs, not the noisy command;
- planned stops with the stopping distance v^2/(2*mu*g) (a share of it) at
  red lights, stop signs, persons and the goal; the end of path is one more
  limit, it no longer overrides red lights and persons;
- stop sign: 2 s from standstill, never again for the same sign; crosswalk
  and inherent collision really slow the car; battery empty latches;
- wet road mu comes from the caller each tick (0.5 wet by default);
- stp search: noise-seeded, deterministic, one pass with a 4 m abort, three
  noise realisations per candidate, compiled and spread over processes.
"""

from cosim.control.controller import ControlError, Controller, ControllerState, control_params
from cosim.control.factory import make_controller, stp_for_path
from cosim.control.kinematic import KinematicCar
from cosim.control.rules import RuleParams, SpeedLimit, TrafficRules
from cosim.control.tuning import StpTrial, StpTuning, path_hash, seed_candidates, tune_stp, tuning_key

__all__ = [
    "ControlError", "Controller", "ControllerState", "KinematicCar", "RuleParams", "SpeedLimit",
    "StpTrial", "StpTuning", "TrafficRules", "control_params", "make_controller", "path_hash",
    "seed_candidates", "stp_for_path", "tune_stp", "tuning_key",
]
