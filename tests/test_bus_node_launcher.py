"""The launcher of a master's child nodes: one process forks them all, names them, keeps them supervised
and never leaves one behind (real processes, real Zenoh on loopback)."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest

from cosim.bus.auth import new_secret
from cosim.bus.processes import NodeProcesses
from cosim.bus.zenoh_bus import ZenohTransport
from cosim.bus.zenoh_session import free_loopback_endpoint
from cosim.errors import NodeError
from tests.test_master_loop import _alive

COUNTER = "tests.bus_helpers:CounterNode"
SECRET = new_secret()


def _stat(pid: int) -> list[str]:
    return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()


def _wait(cond, timeout_s: float = 30.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if cond():
            return True
        time.sleep(0.05)
    return cond()


@pytest.fixture
def launched(tmp_path):
    ep = free_loopback_endpoint()
    procs = NodeProcesses([COUNTER, "echo"], ep, log_dir=tmp_path, secret=SECRET)
    procs.prepare()
    tr = ZenohTransport(ep, node_timeout_s=30.0, startup_timeout_s=60.0, supervisor=procs.check, secret=SECRET,
                        on_listening=procs.start)
    try:
        yield procs, tr, tmp_path
    finally:
        tr.close()
        procs.stop()


def test_one_launcher_forks_every_node_in_its_own_process_group_named_and_without_the_secret_in_sight(launched):
    procs, tr, tmp_path = launched
    tr.open("run-L", [COUNTER, "echo"])
    tr.setup(COUNTER, {"seed": 1})
    assert tr.step(COUNTER, 0, 1.0)["tick"] == 0
    launcher = procs._launcher.pid
    for name in (COUNTER, "echo"):
        pid = procs.pid(name)
        assert int(_stat(pid)[1]) == launcher            # forked by the launcher
        assert os.getpgid(pid) == pid                    # a group of its own: a terminal's Ctrl-C is the master's
        assert os.getsid(pid) == os.getsid(0)            # the master's session: its nice values weigh against SUMO's
        cmdline = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
        # the secret came in its environment (it answered sealed frames), never on its command line
        assert f"cosim node {name} --connect" in cmdline and SECRET.hex() not in cmdline
    assert (tmp_path / f"node_{COUNTER.replace(':', '.')}.log").read_text().count("waiting for a run") == 1
    pids = [procs.pid(n) for n in (COUNTER, "echo")]
    tr.close()
    procs.stop()
    assert not any(_alive(p) for p in pids + [launcher])


def test_a_node_that_exits_is_reported_with_its_code(launched):
    procs, tr, _ = launched
    tr.open("run-X", [COUNTER, "echo"])
    tr.setup(COUNTER, {"seed": 1})
    with pytest.raises(NodeError, match=r"node tests.bus_helpers:CounterNode \(pid \d+\) exited with code 7"):
        tr.call(COUNTER, "crash", None)
    os.kill(procs.pid("echo"), signal.SIGKILL)
    assert _wait(lambda: "echo" in procs._exits)
    assert procs._exits["echo"] == -signal.SIGKILL


def test_a_launcher_killed_takes_its_nodes_with_it_and_the_master_hears_of_it(launched):
    procs, tr, tmp_path = launched
    tr.open("run-K", [COUNTER, "echo"])
    pids = [procs.pid(n) for n in (COUNTER, "echo")]
    os.kill(procs._launcher.pid, signal.SIGKILL)
    with pytest.raises(NodeError, match=r"node launcher \(pid \d+\) exited with code -9.*node_launcher.log"):
        assert _wait(lambda: procs.check() and False, 10.0)
    # each node sees its parent go (it checks every 0.25 s) and exits
    assert _wait(lambda: not any(_alive(p) for p in pids)), [(p, _alive(p)) for p in pids]


def test_a_master_that_vanishes_leaves_no_node_behind(tmp_path):
    """The master's end of the launcher's input closes (it died): the launcher stops its nodes and exits."""
    ep = free_loopback_endpoint()
    procs = NodeProcesses(["echo"], ep, log_dir=tmp_path, secret=SECRET)
    procs.start()
    pid = procs.pid("echo")
    assert _alive(pid)
    procs._launcher.stdin.close()  # as when the master's process is gone
    assert _wait(lambda: not _alive(pid))
    assert procs._launcher.wait(timeout=30) == 0
    procs.stop()


def test_a_node_set_up_before_the_others_joined(launched):
    """``open(first=...)`` waits for one node; the other is found when it is first addressed."""
    procs, tr, _ = launched
    tr.open("run-F", [COUNTER, "echo"], first=[COUNTER])
    assert "echo" not in tr._instances
    assert tr.setup(COUNTER, {"seed": 2})["pid"] == procs.pid(COUNTER)
    got = tr.setup_many({"echo": None})
    assert set(got) == {"echo"} and "echo" in tr._instances
    assert tr.step(COUNTER, 0, 1.0)["tick"] == 0


def test_no_child_nodes_start_no_launcher(tmp_path):
    """Every node started by hand (transport.external_nodes lists all): nothing is launched or supervised."""
    procs = NodeProcesses([], free_loopback_endpoint(), log_dir=tmp_path, secret=SECRET)
    procs.prepare()
    procs.start()
    procs.check()
    assert procs._launcher is None and not (tmp_path / "node_launcher.log").exists()
    procs.stop()
