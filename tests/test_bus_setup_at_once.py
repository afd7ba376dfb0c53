"""Set-ups sent at once over Zenoh: several requests outstanding, each reply matched to its own request."""

from __future__ import annotations

import threading
import time

import pytest

from cosim.bus.messages import PONG
from cosim.bus.transport import InProcessTransport
from cosim.bus.zenoh_bus import ZenohTransport
from cosim.bus.zenoh_node import NodeServer
from cosim.bus.zenoh_session import free_loopback_endpoint
from cosim.errors import NodeError
from tests.test_bus_lockstep import COUNTER, SECRET, _reference_totals

CLOCK = "tests.bus_helpers:SetupClockNode"
OTHER = "tests.bus_helpers:OtherSetupClockNode"


@pytest.fixture
def served():
    """A Zenoh master transport and three nodes served from threads of this process."""
    ep = free_loopback_endpoint()
    servers = {name: NodeServer(name, ep, SECRET) for name in (CLOCK, OTHER, COUNTER)}
    threads = [threading.Thread(target=s.serve, daemon=True) for s in servers.values()]
    for th in threads:
        th.start()
    tr = ZenohTransport(ep, node_timeout_s=5.0, startup_timeout_s=30.0, secret=SECRET)
    tr.open("run-A", list(servers))
    yield tr, servers
    tr.close()
    for s in servers.values():
        s.stop()
    for th in threads:
        th.join(5)


def test_set_ups_sent_at_once_run_side_by_side_and_each_gets_its_own_reply(served):
    tr, _ = served
    got = tr.setup_many({CLOCK: {"sleep_s": 1.0, "who": "a"}, OTHER: {"sleep_s": 1.0, "who": "b"}})
    a, b = got[CLOCK], got[OTHER]
    # both nodes were in their set-up at the same time: the second was sent before the first was answered
    assert a["began"] < b["ended"] and b["began"] < a["ended"]
    # and each reply went to its own request: the nodes kept their own configuration
    assert tr.step(CLOCK, 0, 1)["config"]["who"] == "a"
    assert tr.step(OTHER, 0, 2)["config"]["who"] == "b"
    assert tr.counters.stale_dropped == 0


def test_a_failed_set_up_among_several_is_named_and_the_late_replies_count_as_stale(served):
    tr, _ = served
    with pytest.raises(NodeError, match=r"OtherSetupClockNode failed in setup: ValueError: asked to fail"):
        tr.setup_many({CLOCK: {"sleep_s": 1.5}, OTHER: {"fail": True}})
    deadline = time.monotonic() + 30.0  # the other node's reply still comes, to a call that gave up
    while tr.counters.stale_dropped < 1 and time.monotonic() < deadline:
        time.sleep(0.05)
    assert tr.counters.stale_dropped == 1
    # the transport and the node that set up are still in step
    assert tr.step(CLOCK, 0, "x")["inputs"] == "x"


def test_setup_and_step_sends_both_before_the_masters_own_work(served):
    tr, servers = served
    server = servers[COUNTER]
    answered = []  # the kinds of the node's answers other than discovery's (a late ping's pong may come too)
    reply = server._reply

    def counting_reply(env, query):
        if env.kind != PONG:
            answered.append(env.kind)
        return reply(env, query)

    server._reply = counting_reply
    handled = []

    def while_node_works():  # the node answers both requests while the master is busy here
        deadline = time.monotonic() + 30.0
        while len(answered) < 2 and time.monotonic() < deadline:
            time.sleep(0.01)
        handled.append(len(answered))

    setup_reply, step_reply = tr.setup_and_step(COUNTER, {"seed": 5}, 0, 0.0, while_node_works=while_node_works)
    assert handled == [2]
    assert isinstance(setup_reply["pid"], int)
    ref = _reference_totals(3)
    assert step_reply["total"] == ref[0]
    assert [tr.step(COUNTER, k, float(k))["total"] for k in (1, 2)] == ref[1:]


def test_setup_many_runs_the_masters_work_while_the_nodes_set_up(served):
    from tests.bus_helpers import SetupClockNode

    tr, _ = served
    SetupClockNode.began_at.clear()
    during = []

    def while_nodes_work():  # both set-ups (1 s each) have begun, and are still under way, while the master works
        deadline = time.monotonic() + 30.0
        while len(SetupClockNode.began_at) < 2 and time.monotonic() < deadline:
            time.sleep(0.01)
        during.append(time.monotonic())

    got = tr.setup_many({CLOCK: {"sleep_s": 1.0, "who": "a"}, OTHER: {"sleep_s": 1.0, "who": "b"}},
                        while_nodes_work=while_nodes_work)
    assert len(during) == 1
    for reply in got.values():
        assert reply["began"] < during[0] < reply["ended"]


def test_setup_many_that_fails_in_the_masters_work_drops_the_nodes_replies(served):
    tr, _ = served

    def while_nodes_work():
        raise RuntimeError("the FMU lacks a variable")

    with pytest.raises(RuntimeError, match="lacks a variable"):
        tr.setup_many({CLOCK: {"sleep_s": 0.2}}, while_nodes_work=while_nodes_work)
    deadline = time.monotonic() + 30.0  # the node's reply still comes, to a call that gave up
    while tr.counters.stale_dropped < 1 and time.monotonic() < deadline:
        time.sleep(0.05)
    assert tr.counters.stale_dropped == 1


def test_in_process_setup_many_and_setup_and_step_give_the_same_answers():
    t = InProcessTransport()
    t.open("ref", [COUNTER, CLOCK])
    after = []
    got = t.setup_many({CLOCK: {"who": "a"}}, while_nodes_work=lambda: after.append(time.monotonic()))
    assert got[CLOCK]["ended"] >= got[CLOCK]["began"]
    assert after and after[0] >= got[CLOCK]["ended"]  # in process: the set-ups, then the master's work
    called = []
    _, step_reply = t.setup_and_step(COUNTER, {"seed": 5}, 0, 0.0, while_node_works=lambda: called.append(1))
    assert step_reply["total"] == _reference_totals(1)[0]
    assert called == []  # nothing runs in another process: no work to overlap
