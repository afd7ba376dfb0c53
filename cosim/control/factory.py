"""The controller a scenario asks for, and for a look-ahead tuned per path ("auto") its re-tuning after a replan.

The first path's look-ahead is tuned by the caller (the master, with its disk cache); each later path
(a replan: a kidnap, passing a standing car) is tuned here when the controller takes it, once per path:
the result is kept in memory by :func:`~cosim.control.tuning.tuning_key` (path and scenario), so the
cost is paid at the replan, never per tick, and a path seen again costs a dictionary look-up.
"""

from __future__ import annotations

from collections import OrderedDict

from cosim.control.controller import STP_MAX, ControlError, Controller
from cosim.control.tuning import tune_stp, tuning_key
from cosim.scenario import Scenario
from cosim.world.state import ReferencePath

#: tuned look-aheads kept (paths of one process's runs)
TUNED_KEPT = 64

_TUNED: OrderedDict[str, float] = OrderedDict()


def stp_for_path(path: ReferencePath, scenario: Scenario) -> float:
    """The tuned look-ahead step of ``path`` (:func:`~cosim.control.tuning.tune_stp`), tuned once per path."""
    key = tuning_key(path, scenario)
    if key in _TUNED:
        _TUNED.move_to_end(key)
        return _TUNED[key]
    stp = float(tune_stp(path, scenario).stp)
    _TUNED[key] = stp
    while len(_TUNED) > TUNED_KEPT:
        _TUNED.popitem(last=False)
    return stp


def make_controller(scenario: Scenario, path: ReferencePath, stp: float | None = None) -> Controller:
    """The controller the scenario asks for (controller.kind), following ``path``.

    ``stp`` overrides scenario.controller.stp; when the scenario says "auto" the
    caller tunes first (:func:`cosim.control.tune_stp`) and passes the result,
    and every later path (:meth:`Controller.replace_path`) is tuned by
    :func:`stp_for_path`. Stanley and pure pursuit do not use stp.
    """
    cfg = scenario.controller
    auto = cfg.kind == "avatar" and cfg.stp == "auto"
    if stp is None:
        if auto:
            raise ControlError("controller.stp is \"auto\": tune it first with "
                               "cosim.control.tune_stp(path, scenario) and pass stp=result.stp")
        stp = STP_MAX if cfg.stp == "auto" else cfg.stp
    retune = (lambda new_path: stp_for_path(new_path, scenario)) if auto else None
    return Controller(cfg.kind, path, scenario.vehicle, cfg, scenario.simulation.dt_s, stp=stp, retune_stp=retune)
