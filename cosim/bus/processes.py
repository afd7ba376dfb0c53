"""Node processes started by the master, and their supervision.

Each node runs as ``python -m cosim.cli node NAME --connect ENDPOINT`` in its
own session; it gets the run's bus secret in its own environment
(``COSIM_BUS_SECRET``), never on its command line where ``ps`` would show it. The
children start once the master listens (``start(endpoint)``: the port may
have been chosen again), in their own session (so a Ctrl-C in the terminal reaches only the master, which then
stops the children itself). ``check()`` raises :class:`NodeError` naming a
child that exited; the transport calls it between 0.1 s wait slices, so a
dead node is noticed well within a second.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

from cosim import paths
from cosim.bus.auth import SECRET_ENV
from cosim.errors import NodeError


#: set (to 1) for a child that logs in to Zenoh with the user/password derived from the run's secret
USRPWD_ENV = "COSIM_ZENOH_USRPWD"


class NodeProcesses:
    """The master's child node processes: start, supervise, stop."""

    def __init__(self, names: list[str], endpoint: str, config_file: str | None = None,
                 log_dir: Path | None = None, secret: bytes | None = None, zenoh_usrpwd: bool = False) -> None:
        self.names = list(names)
        self.endpoint = endpoint
        self.secret = secret
        self.zenoh_usrpwd = zenoh_usrpwd
        self.config_file = config_file
        self.log_dir = Path(log_dir) if log_dir else None
        self.procs: dict[str, subprocess.Popen] = {}
        self._logs: dict[str, object] = {}

    def log_path(self, name: str) -> Path | None:
        return self.log_dir / f"node_{name.replace(':', '.')}.log" if self.log_dir else None

    def start(self, endpoint: str | None = None) -> None:
        """Start every child node, connecting to ``endpoint`` (default: the one given at construction)."""
        if endpoint:
            self.endpoint = endpoint
        if self.procs:
            return
        env = dict(os.environ, COSIM_NODE_PARENT_PID=str(os.getpid()), COSIM_NODE_ONCE="1",
                   PYTHONUNBUFFERED="1")
        env.pop(SECRET_ENV, None)
        env.pop(USRPWD_ENV, None)
        if self.secret is not None:
            env[SECRET_ENV] = self.secret.hex()
            if self.zenoh_usrpwd:
                env[USRPWD_ENV] = "1"
        cwd = paths.PROJECT_ROOT if paths.PROJECT_ROOT.is_dir() else None
        if self.log_dir:
            self.log_dir.mkdir(parents=True, exist_ok=True)
        for name in self.names:
            cmd = [sys.executable, "-m", "cosim.cli", "node", name, "--connect", self.endpoint]
            if self.config_file:
                cmd += ["--zenoh-config", str(self.config_file)]
            out = open(self.log_path(name), "w") if self.log_dir else subprocess.DEVNULL
            if self.log_dir:
                self._logs[name] = out
            self.procs[name] = subprocess.Popen(cmd, env=env, cwd=cwd, stdin=subprocess.DEVNULL, stdout=out,
                                                stderr=subprocess.STDOUT, start_new_session=True)

    def pid(self, name: str) -> int:
        return self.procs[name].pid

    def check(self) -> None:
        """Raise NodeError if a child node process has exited."""
        for name, p in self.procs.items():
            rc = p.poll()
            if rc is not None:
                where = f"; its output is in {self.log_path(name)}" if self.log_dir else ""
                how = f"was killed by signal {-rc}" if rc < 0 else f"exited with code {rc}"
                raise NodeError(f"node {name} (pid {p.pid}) {how} during the run{where}")

    def stop(self, timeout_s: float = 2.0) -> None:
        """Ask every child to stop (SIGTERM), then kill the ones still there after ``timeout_s``."""
        for p in self.procs.values():
            if p.poll() is None:
                try:
                    p.send_signal(signal.SIGTERM)
                except OSError:
                    pass
        for p in self.procs.values():
            try:
                p.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=timeout_s)
        for f in self._logs.values():
            try:
                f.close()
            except Exception:
                pass
        self._logs.clear()
