"""Can sumo-gui open a window here? Checked before any work of `cosim run --gui`."""

from __future__ import annotations

import os

from cosim.errors import MissingPartError
from cosim.world.sumo_tools import sumo_binary


def require_display() -> None:
    """Raise MissingPartError unless sumo-gui can open a window (a display, and sumo-gui installed).

    `cosim run --gui` calls it before any work, so a run never plans and tunes only to fail at SUMO's start.
    """
    if os.name != "nt" and not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        raise MissingPartError("--gui needs a display (DISPLAY is not set): run without --gui, on a desktop, "
                               "with X forwarding (ssh -X), or under a virtual display (xvfb-run cosim run --gui)")
    display = os.environ.get("DISPLAY", "")
    if os.name != "nt" and display and not os.environ.get("WAYLAND_DISPLAY") and not x_display_answers(display):
        # else sumo-gui fails to open it and TraCI retries for a minute before saying only "could not connect"
        raise MissingPartError(f"--gui: the X display DISPLAY={display} does not answer (no X server there; "
                               "a stale DISPLAY from an old session?): run without --gui, or set DISPLAY to a "
                               "running X server")
    sumo_binary("sumo-gui")  # a missing binary is named here too, not after the planning


def x_display_answers(display: str, timeout_s: float = 1.0) -> bool:
    """True when an X server accepts a connection at ``display`` (``:N``, ``unix:N``, ``host:N``, ``.S`` screen).

    Local displays are tried on the abstract and the file socket ``/tmp/.X11-unix/XN``, others on TCP 6000+N.
    An address this cannot parse is given the benefit of the doubt (True).
    """
    import socket

    host, sep, rest = display.rpartition(":")
    number = rest.split(".", 1)[0]
    if not sep or not number.isdigit() or host.startswith("/"):  # e.g. XQuartz's launchd socket path
        return True
    if host in ("", "unix"):
        for address in (f"\0/tmp/.X11-unix/X{number}", f"/tmp/.X11-unix/X{number}"):
            with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as sock:
                sock.settimeout(timeout_s)
                try:
                    sock.connect(address)
                    return True
                except OSError:
                    continue
        return False
    try:
        with socket.create_connection((host, 6000 + int(number)), timeout=timeout_s):
            return True
    except OSError:
        return False
