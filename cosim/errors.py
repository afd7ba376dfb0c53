"""Errors a user can act on: each message names the thing and the fix; the CLI exits non-zero."""

from __future__ import annotations


class CosimError(Exception):
    """Base of user-facing errors. ``exit_code`` is what `cosim` exits with."""

    exit_code = 2


class MissingPartError(CosimError):
    """A part of the system the command needs is not available (not built, not installed)."""

    exit_code = 3


class NodeError(CosimError):
    """A node did not answer, died, or answered wrongly during a run."""

    exit_code = 4


def missing_package(package: str, needed_for: str) -> MissingPartError:
    """The one error for a third-party package that cannot be imported: it names the package and the fix."""
    return MissingPartError(f"{needed_for} needs the Python package {package}, which is not installed (or broken): "
                            f"pip install {package}  (or reinstall gnc-cosim: pip install -e .)")


class Interrupted(KeyboardInterrupt):
    """A run stopped by a signal (SIGINT = Ctrl-C, SIGTERM); exits 128 + the signal's number (130, 143)."""

    def __init__(self, signal_name: str = "SIGINT", signal_number: int = 2) -> None:
        super().__init__(signal_name)
        self.signal_name = signal_name
        self.exit_code = 128 + signal_number

    def describe(self) -> str:
        return "interrupted (Ctrl-C, SIGINT)" if self.signal_name == "SIGINT" else f"interrupted ({self.signal_name})"
