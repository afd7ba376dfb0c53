"""Errors of the vehicle FMU adapter: each names the FMU, what is wrong and how to fix it."""

from __future__ import annotations

from cosim.errors import CosimError


class VehicleFmuError(CosimError):
    """Base of vehicle FMU errors."""


class FmuFileError(VehicleFmuError):
    """The file is missing, not an FMU, not Co-Simulation, or has no binary for this machine."""


class FmuInterfaceError(VehicleFmuError):
    """A variable we need is missing from the FMU or has the wrong type or causality."""


class FmuCallError(VehicleFmuError):
    """An FMI call (instantiate, initialise, doStep, ...) failed; the message holds the FMU's own log."""
