"""The process that starts a master's child nodes: it loads what they share once, then forks each node.

Four fresh Pythons importing numpy, pydantic, the bus and numba each cost the set-up of a run about
4 s of CPU on a machine whose cores SUMO's net load also needs. This launcher imports the bus once
(:data:`SHARED_MODULES`) and forks guidance, the node the master waits for first; then it loads the
scenario's models (:data:`SHARED_AFTER_FIRST`; before guidance's fork when the master is not listening
yet, which is the usual case) and forks navigation; then it sets up numba's target
and forks the two nodes that compile with it (:data:`NUMBA_NODES`). Each node process loads only its
own part on top.

It runs as ``python -m cosim.bus.node_launcher`` (started by :class:`.processes.NodeProcesses`), and
talks to the master over its standard streams, one line each way at a time:

* in: one JSON line ``{"endpoint", "nodes": [[name, log path or null], ...], "config_file"}``
  once the master listens; then ``stop`` (or the end of the stream: the master is gone), and the
  launcher stops its nodes (SIGTERM, then SIGKILL after :data:`STOP_GRACE_S`) and exits;
* out: ``started NAME PID`` per node, ``exited NAME CODE`` per node that ended (CODE as
  ``subprocess`` gives it: negative for a signal), ``done`` before it exits.

Each node runs in its own process group (a terminal's Ctrl-C reaches the master alone, which stops
the run), writes to its own log and gets the run's secret from the environment the launcher got (never
on a command line). It shows in ``ps`` as ``cosim node NAME``. The launcher and the nodes stay in the
master's session: Linux schedules a session's processes as one group (autogroup), and a nice value
weighs only against threads of the same group, so the lower priority of the later parts' loading
yields the cores to SUMO's net load only when they share the master's session.
"""

from __future__ import annotations

import importlib
import json
import os
import select
import signal
import sys
import threading
import time
import traceback

#: imported before any fork: the bus (with numpy); guidance is forked then
SHARED_MODULES = ("cosim.bus.zenoh_node",)
#: what every node's set-up decodes (the scenario's models): imported while the launcher waits for the master's
#: order, or else after guidance's fork (guidance then loads it itself), before the others'
SHARED_AFTER_FIRST = ("cosim.scenario",)
#: forked after numba's CPU target is set up in the launcher (their parts compile with numba)
NUMBA_NODES = ("sensors", "control")
#: a node still there this long after SIGTERM is killed
STOP_GRACE_S = 2.0


def _import_all(modules: tuple[str, ...]) -> None:
    for module in modules:
        if module not in sys.modules:
            try:
                importlib.import_module(module)
            except Exception:  # noqa: BLE001 - the nodes' own imports report it in their logs
                pass


def _say(*words: object) -> None:
    os.write(1, (" ".join(str(w) for w in words) + "\n").encode())


def _preload_numba() -> None:
    """numba and its CPU target, in a thread of low priority (the nodes that need it are not the first the
    master needs); the nodes are forked from the main thread afterwards, at normal priority."""
    from cosim.bus.nodes import warm_numba, lower_thread_priority

    def load() -> None:
        lower_thread_priority()
        try:
            importlib.import_module("numba")
            warm_numba()
        except Exception:  # noqa: BLE001 - each node's own import then reports the problem in its log
            pass

    thread = threading.Thread(target=load, name="preload-numba")
    thread.start()
    thread.join()


def _run_node(name: str, log_path: str | None, order: dict, launcher_pid: int) -> int:
    """In the forked child: its own process group, streams and title, then the node's server until the run ends."""
    os.setpgid(0, 0)
    for sig in (signal.SIGTERM, signal.SIGCHLD, signal.SIGHUP):
        signal.signal(sig, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    null = os.open(os.devnull, os.O_RDWR)
    out = os.open(log_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644) if log_path else null
    os.dup2(null, 0)
    os.dup2(out, 1)
    os.dup2(out, 2)
    for fd in {null, out}:
        os.close(fd)
    try:
        import setproctitle

        setproctitle.setproctitle(f"cosim node {name} --connect {order['endpoint']}")
    except ImportError:
        pass
    from cosim.bus.auth import SECRET_ENV, SecretSource
    from cosim.bus.processes import USRPWD_ENV
    from cosim.bus.zenoh_node import serve_node

    secrets = SecretSource(None, os.environ.get(SECRET_ENV))
    return serve_node(name, order["endpoint"], secrets, config_file=order.get("config_file"), once=True,
                      parent_pid=launcher_pid, zenoh_usrpwd=os.environ.get(USRPWD_ENV) == "1")


def _fork(name: str, log_path: str | None, order: dict) -> int:
    launcher_pid = os.getpid()
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid == 0:
        code = 1
        try:
            code = _run_node(name, log_path, order, launcher_pid)
        except SystemExit as e:
            code = e.code if isinstance(e.code, int) else 1
        except KeyboardInterrupt:
            code = 130
        except BaseException:  # noqa: BLE001 - the log shows it; the launcher reports the exit code
            traceback.print_exc()
        finally:
            try:
                sys.stdout.flush()
                sys.stderr.flush()
            finally:
                os._exit(code)
    return pid


class _Commands:
    """The master's lines on standard input, read unbuffered (so ``select`` tells the truth)."""

    def __init__(self) -> None:
        self._buf = b""
        self.closed = False

    def ready(self, timeout_s: float) -> bool:
        return b"\n" in self._buf or self.closed or bool(select.select([0], [], [], timeout_s)[0])

    def line(self) -> str:
        """The next line, or "" at the end of the stream."""
        while b"\n" not in self._buf and not self.closed:
            chunk = os.read(0, 4096)
            if not chunk:
                self.closed = True
            self._buf += chunk
        if b"\n" not in self._buf:
            rest, self._buf = self._buf, b""
            return rest.decode()
        first, self._buf = self._buf.split(b"\n", 1)
        return first.decode() + "\n"


class _Children:
    """The forked nodes by pid, reaped as they exit."""

    def __init__(self) -> None:
        self.names: dict[int, str] = {}

    def add(self, name: str, pid: int) -> None:
        self.names[pid] = name
        _say("started", name, pid)

    def reap(self) -> None:
        while self.names:
            try:
                pid, status = os.waitpid(-1, os.WNOHANG)
            except ChildProcessError:
                self.names.clear()
                return
            if pid == 0:
                return
            name = self.names.pop(pid, None)
            if name is not None:
                _say("exited", name, os.waitstatus_to_exitcode(status))

    def signal_all(self, sig: int) -> None:
        for pid in list(self.names):
            try:
                os.kill(pid, sig)
            except ProcessLookupError:
                pass

    def stop(self) -> None:
        self.reap()
        self.signal_all(signal.SIGTERM)
        deadline = time.monotonic() + STOP_GRACE_S
        while self.names and time.monotonic() < deadline:
            time.sleep(0.02)
            self.reap()
        if self.names:
            self.signal_all(signal.SIGKILL)
            while self.names:
                time.sleep(0.02)
                self.reap()


def main() -> int:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a Ctrl-C reaches the master, which stops the nodes
    for module in SHARED_MODULES:
        importlib.import_module(module)
    from cosim.bus.nodes import FIRST_PART
    commands = _Commands()
    if not commands.ready(0.0):  # the master is not listening yet: what guidance shares with the others, now
        _import_all(SHARED_AFTER_FIRST)
    line = commands.line()
    if not line.strip() or line.strip() == "stop":
        _say("done")
        return 0
    order = json.loads(line)
    nodes = [(str(n), p) for n, p in order["nodes"]]
    children = _Children()
    first = [n for n in nodes if n[0] not in NUMBA_NODES]
    later = [n for n in nodes if n[0] in NUMBA_NODES]
    first.sort(key=lambda n: n[0] != FIRST_PART)
    for name, log_path in first:
        if name != FIRST_PART:
            _import_all(SHARED_AFTER_FIRST)
        children.add(name, _fork(name, log_path, order))
    if later:
        _import_all(SHARED_AFTER_FIRST)
        _preload_numba()
        for name, log_path in later:
            children.add(name, _fork(name, log_path, order))
    try:
        while children.names:
            ready = commands.ready(0.1)
            children.reap()
            if ready:
                cmd = commands.line()
                if not cmd or cmd.strip() == "stop":  # asked to, or the master is gone
                    break
    finally:
        children.stop()
        _say("done")
    return 0


if __name__ == "__main__":
    sys.exit(main())
