"""Node processes started by the master, and their supervision.

The master starts one launcher process (``python -m cosim.bus.node_launcher``, in its own process
group, so a Ctrl-C in the terminal reaches only the master, which then stops the nodes itself). It
loads what the nodes share while the master sets up, and forks each node once the master listens
(``start(endpoint)``: the port may have been chosen again). Each node runs in a process group of its
own, all in the master's session (see the launcher on why), and shows in ``ps`` as ``cosim node NAME``; it gets the run's bus secret in its environment
(``COSIM_BUS_SECRET``), never on a command line where ``ps`` would show it. ``check()`` raises
:class:`NodeError` naming a node that exited, as the launcher reports it; the transport calls it
between 0.1 s wait slices, so a dead node is noticed well within a second.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

from cosim import paths
from cosim.bus.auth import SECRET_ENV
from cosim.bus.node_launcher import STOP_GRACE_S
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
        self._launcher: subprocess.Popen | None = None
        self._launcher_log = None
        self._ordered = False
        self._pids: dict[str, int] = {}
        self._exits: dict[str, int] = {}
        self._done = False
        self._changed = threading.Condition()
        self._reader: threading.Thread | None = None

    def log_path(self, name: str) -> Path | None:
        return self.log_dir / f"node_{name.replace(':', '.')}.log" if self.log_dir else None

    @property
    def launcher_log_path(self) -> Path | None:
        return self.log_dir / "node_launcher.log" if self.log_dir else None

    def prepare(self) -> None:
        """Start the launcher, which loads what the nodes share until :meth:`start` (call it early)."""
        if self._launcher is not None or not self.names:  # every node started by hand: nothing to launch
            return
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        env.pop(SECRET_ENV, None)
        env.pop(USRPWD_ENV, None)
        if self.secret is not None:
            env[SECRET_ENV] = self.secret.hex()
            if self.zenoh_usrpwd:
                env[USRPWD_ENV] = "1"
        cwd = paths.PROJECT_ROOT if paths.PROJECT_ROOT.is_dir() else None
        err = subprocess.DEVNULL
        if self.log_dir:
            self.log_dir.mkdir(parents=True, exist_ok=True)
            err = self._launcher_log = open(self.launcher_log_path, "w")
        self._launcher = subprocess.Popen([sys.executable, "-m", "cosim.bus.node_launcher"], env=env, cwd=cwd,
                                          stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=err,
                                          process_group=0)
        self._reader = threading.Thread(target=self._read_reports, name="node-launcher-reports", daemon=True)
        self._reader.start()

    def start(self, endpoint: str | None = None) -> None:
        """Start every child node, connecting to ``endpoint`` (default: the one given at construction)."""
        if endpoint:
            self.endpoint = endpoint
        if self._ordered or not self.names:
            return
        self.prepare()
        order = {"endpoint": self.endpoint, "config_file": str(self.config_file) if self.config_file else None,
                 "nodes": [[name, str(self.log_path(name)) if self.log_dir else None] for name in self.names]}
        self._ordered = True
        self._send(json.dumps(order))

    def _send(self, line: str) -> None:
        try:
            self._launcher.stdin.write((line + "\n").encode())
            self._launcher.stdin.flush()
        except (BrokenPipeError, ValueError, OSError):
            pass  # the launcher is gone: check() says so

    def _read_reports(self) -> None:
        for raw in self._launcher.stdout:
            words = raw.decode(errors="replace").split()
            with self._changed:
                if len(words) == 3 and words[0] == "started":
                    self._pids[words[1]] = int(words[2])
                elif len(words) == 3 and words[0] == "exited":
                    self._exits[words[1]] = int(words[2])
                elif words == ["done"]:
                    self._done = True
                self._changed.notify_all()
        with self._changed:
            self._done = True
            self._changed.notify_all()

    def pid(self, name: str, timeout_s: float = 60.0) -> int:
        """The node's process id (waits until the launcher has forked it)."""
        with self._changed:
            if not self._changed.wait_for(lambda: name in self._pids or self._done, timeout_s):
                raise NodeError(f"node {name} was not started within {timeout_s:g} s")
            if name not in self._pids:
                raise NodeError(f"node {name} was not started: {self._launcher_problem()}")
            return self._pids[name]

    def _launcher_problem(self) -> str:
        rc = self._launcher.poll() if self._launcher else None
        where = f"; its output is in {self.launcher_log_path}" if self.log_dir else ""
        return f"the node launcher (pid {self._launcher.pid}) exited with code {rc}{where}"

    def check(self) -> None:
        """Raise NodeError if a child node process has exited (or the launcher before starting them all)."""
        launcher_gone = self._launcher is not None and self._launcher.poll() is not None
        with self._changed:
            if launcher_gone:  # its last reports may still be in the pipe
                self._changed.wait_for(lambda: self._done, 2.0)
            for name in self.names:
                if name in self._exits:
                    rc = self._exits[name]
                    where = f"; its output is in {self.log_path(name)}" if self.log_dir else ""
                    how = f"was killed by signal {-rc}" if rc < 0 else f"exited with code {rc}"
                    raise NodeError(f"node {name} (pid {self._pids.get(name)}) {how} during the run{where}")
        if launcher_gone:
            raise NodeError(f"the run's nodes are gone: {self._launcher_problem()}")

    def stop(self, timeout_s: float = 2.0) -> None:
        """Ask every child to stop (SIGTERM), then kill the ones still there after ``timeout_s``."""
        if self._launcher is None:
            return
        self._send("stop")
        try:
            self._launcher.stdin.close()
        except OSError:
            pass
        try:
            self._launcher.wait(timeout=timeout_s + STOP_GRACE_S + 5.0)
        except subprocess.TimeoutExpired:  # a launcher that does not answer: its nodes and it go by force
            with self._changed:
                alive = [pid for name, pid in self._pids.items() if name not in self._exits]
            for pid in alive:
                try:
                    os.kill(pid, signal.SIGKILL)
                except OSError:
                    pass
            self._launcher.kill()
            self._launcher.wait(timeout=timeout_s)
        if self._reader is not None:
            self._reader.join(timeout=timeout_s)
        if self._launcher_log is not None:
            self._launcher_log.close()
            self._launcher_log = None
