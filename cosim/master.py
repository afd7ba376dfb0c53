"""The 0.1 s co-simulation loop."""

from __future__ import annotations

from cosim.errors import MissingPartError


def run_command(scenario, transport=None, out=None, gui=False, real_time=False, progress=True) -> None:
    raise MissingPartError(
        "cosim run: the closed loop is not wired yet in this build "
        "(missing: guidance, navigation, control, vehicle FMU, traffic bridge, master loop)")
