"""``cosim studio``: make the token, pick the folders, start uvicorn, open a browser when there is one."""

from __future__ import annotations

import ipaddress
import os
import secrets
import sys
import threading
import webbrowser
from pathlib import Path

from cosim import paths
from cosim.errors import CosimError
from cosim.studio.app import StudioState, create_app
from cosim.studio.confine import DataRoots
from cosim.studio.guard import GuardConfig, server_names

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765
#: uploads (map images) and JSON bodies larger than this are refused
MAX_BODY_MB = 25.0


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def build_app(host: str = DEFAULT_HOST, port: int = DEFAULT_PORT, root: Path | None = None,
              dirs: list[Path] | None = None, max_body_mb: float = MAX_BODY_MB, token: str | None = None):
    """The guarded app and its state for a server at host:port over ``root``'s data folders (and ``dirs``)."""
    roots = DataRoots(Path(root) if root is not None else paths.PROJECT_ROOT, list(dirs or []))
    origins, hosts = server_names(host, port)
    guard = GuardConfig(token=token or secrets.token_urlsafe(32), origins=origins, hosts=hosts,
                        max_body_bytes=int(max_body_mb * 1024 * 1024))
    state = StudioState(roots, guard)
    return create_app(state), state


def browser_available() -> bool:
    """A browser we may open: not under tests or CI, and a display (or macOS/Windows) to show it on."""
    if os.environ.get("PYTEST_CURRENT_TEST") or os.environ.get("CI") or os.environ.get("COSIM_STUDIO_NO_BROWSER"):
        return False
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return False
    try:
        webbrowser.get()
    except webbrowser.Error:
        return False
    return True


def studio_command(host: str = DEFAULT_HOST, port: int = DEFAULT_PORT, root: Path | None = None,
                   dirs: list[Path] | None = None, open_browser: bool = True, max_body_mb: float = MAX_BODY_MB) -> None:
    """Serve the studio until Ctrl-C."""
    import uvicorn

    if not 0 < port < 65536:
        raise CosimError(f"--port {port}: give a port between 1 and 65535")
    if root is not None and not Path(root).is_dir():
        raise CosimError(f"--root {root}: no such folder (give the folder holding maps/, scenarios/, runs/)")
    app, state = build_app(host, port, root, dirs, max_body_mb)
    shown = f"[{host}]" if ":" in host else host
    url = f"http://{shown}:{port}/"
    if is_loopback(host):
        print(f"cosim studio on {url} (loopback only: other machines cannot reach it)", flush=True)
    else:
        print(f"warning: cosim studio listens on {host}, reachable from other machines: anyone who can reach "
              f"{url} and open its page can edit {state.roots.root}'s maps and scenarios and start runs. Use the "
              "default --host 127.0.0.1 unless you mean it", file=sys.stderr, flush=True)
        print(f"cosim studio on {url}", flush=True)
    print("folders: " + ", ".join(f"{k} = {v}" for k, v in state.roots.folders.items()), flush=True)
    if open_browser and browser_available():
        threading.Timer(1.0, lambda: webbrowser.open(url)).start()
    uvicorn.run(app, host=host.strip("[]"), port=port, log_level="warning", ws="websockets-sansio")
