"""Lock step over Zenoh with small test nodes: ordering, foreign and stale messages, timeouts, dead nodes."""

from __future__ import annotations

import json
import threading
import time

import numpy as np
import pytest

from cosim.bus import codec
from cosim.bus.auth import REPLIES, REQUESTS, Sealer, new_secret
from cosim.bus.messages import CALL, REPLY, STEP, Envelope
from cosim.bus.processes import NodeProcesses
from cosim.bus.transport import InProcessTransport
from cosim.bus.zenoh_bus import ZenohTransport
from cosim.bus.zenoh_node import NodeServer
from cosim.bus.zenoh_session import free_loopback_endpoint, node_key, open_session
from cosim.errors import NodeError

COUNTER = "tests.bus_helpers:CounterNode"
#: the bus secret of the tests' runs (a run of another secret is a stranger)
SECRET = new_secret()


def _reference_totals(n: int, seed: int = 5) -> list[float]:
    t = InProcessTransport()
    t.open("ref", [COUNTER])
    t.setup(COUNTER, {"seed": seed})
    return [t.step(COUNTER, k, float(k))["total"] for k in range(n)]


@pytest.fixture
def served_counter():
    """A Zenoh master transport and a counter node served from a thread of this process."""
    ep = free_loopback_endpoint()
    server = NodeServer(COUNTER, ep, SECRET)
    th = threading.Thread(target=server.serve, daemon=True)
    th.start()
    tr = ZenohTransport(ep, node_timeout_s=2.0, startup_timeout_s=10.0, secret=SECRET)
    tr.open("run-A", [COUNTER])
    tr.setup(COUNTER, {"seed": 5})
    yield tr, server, ep
    tr.close()
    server.stop()
    th.join(5)


def test_zenoh_steps_match_in_process_bit_for_bit(served_counter):
    tr, _, _ = served_counter
    ref = _reference_totals(50)
    got = [tr.step(COUNTER, k, float(k)) for k in range(50)]
    assert [g["tick"] for g in got] == list(range(50))
    assert [g["total"].hex() for g in got] == [r.hex() for r in ref]
    assert got[-1]["vec"].tobytes() == np.array([ref[-1], 1 / 3, np.pi]).tobytes()


def test_foreign_run_messages_are_ignored_by_the_node(served_counter):
    tr, server, _ = served_counter
    ref = _reference_totals(20)
    for k in range(10):
        assert tr.step(COUNTER, k, float(k))["total"] == ref[k]
    # another run talks to the same node name on the same network: the node must not step for it, whether
    # that run has another secret (unauthenticated) or, by a mistake of its user, the same one (foreign run id)
    instance = tr.describe()["instances"][COUNTER]
    same_secret, other_secret = Sealer(SECRET, REQUESTS), Sealer(new_secret(), REQUESTS)
    for j in range(5):
        for sealer in (same_secret, other_secret):
            tr._pubs[COUNTER].put(sealer.seal(codec.encode(Envelope(
                kind=STEP, node=node_key(COUNTER), run_id="run-B", tick=10 + j, seq=10_000 + j, instance=instance,
                payload=1000.0))))
    for k in range(10, 20):
        assert tr.step(COUNTER, k, float(k))["total"] == ref[k]
    assert server.foreign_dropped == 5 and server.unauthenticated_dropped == 5


def test_foreign_and_stale_replies_are_dropped_and_counted(served_counter):
    tr, _, ep = served_counter
    ref = _reference_totals(10)
    rogue = open_session(connect=[ep])
    sealer = Sealer(SECRET, REPLIES)
    try:
        key = f"cosim/node/{node_key(COUNTER)}/rep"
        instance = tr.describe()["instances"][COUNTER]
        probe = sealer.seal(codec.encode(Envelope(kind=REPLY, node=node_key(COUNTER), run_id="run-B", tick=0,
                                                  seq=0, instance=instance, payload=None)))
        deadline = time.monotonic() + 30.0
        while tr.counters.foreign_dropped == 0 and time.monotonic() < deadline:  # the rogue's link is up
            rogue.put(key, probe)
            time.sleep(0.1)
        foreign0, stale0 = tr.counters.foreign_dropped, tr.counters.stale_dropped
        assert foreign0 > 0
        for k in range(10):
            # a reply of another run, and a late duplicate of this run's previous call, both with plausible seqs
            # and sealed with the run's secret (a node of the run that misbehaves)
            rogue.put(key, sealer.seal(codec.encode(Envelope(kind=REPLY, node=node_key(COUNTER), run_id="run-B",
                                                             tick=k, seq=tr._seq + 1, instance=instance,
                                                             payload={"total": -1.0}))))
            rogue.put(key, sealer.seal(codec.encode(Envelope(kind=REPLY, node=node_key(COUNTER), run_id="run-A",
                                                             tick=k - 1, seq=tr._seq, instance=instance,
                                                             payload={"total": -2.0}))))
            time.sleep(0.01)
            assert tr.step(COUNTER, k, float(k))["total"] == ref[k]
        deadline = time.monotonic() + 30.0
        while (tr.counters.foreign_dropped - foreign0 < 10 or tr.counters.stale_dropped - stale0 < 9) \
                and time.monotonic() < deadline:
            time.sleep(0.05)
    finally:
        rogue.close()
    assert tr.counters.foreign_dropped - foreign0 >= 10
    assert tr.counters.stale_dropped - stale0 >= 9


@pytest.mark.slow
def test_a_node_that_does_not_answer_in_time_is_named(served_counter):
    tr, _, _ = served_counter
    tr.node_timeout_s = 0.5
    t0 = time.monotonic()
    with pytest.raises(NodeError, match=r"node tests.bus_helpers:CounterNode did not answer sleep within 0.5 s"):
        tr._request(COUNTER, CALL, 0, 2.0, op="sleep", timeout_s=0.5, what="sleep")
    assert time.monotonic() - t0 < 1.9  # the reply itself would come at 2 s
    time.sleep(1.8)  # the late reply arrives and is dropped as stale; the next call is answered normally
    assert tr.step(COUNTER, 0, 0.0)["tick"] == 0
    assert tr.counters.stale_dropped >= 1


def test_node_errors_come_back_named(served_counter):
    tr, _, _ = served_counter
    with pytest.raises(NodeError, match="CounterNode failed in fail: ValueError: asked to fail"):
        tr.call(COUNTER, "fail", None)
    # the node is still in step after reporting an error
    assert tr.step(COUNTER, 0, 0.0)["tick"] == 0


def test_dead_child_process_is_noticed_within_a_second(tmp_path):
    ep = free_loopback_endpoint()
    procs = NodeProcesses([COUNTER], ep, log_dir=tmp_path, secret=SECRET)
    procs.start()
    tr = ZenohTransport(ep, node_timeout_s=30.0, startup_timeout_s=60.0, supervisor=procs.check, secret=SECRET)
    try:
        tr.open("run-C", [COUNTER])
        tr.setup(COUNTER, {"seed": 1})
        assert tr.step(COUNTER, 0, 1.0)["tick"] == 0
        t0 = time.monotonic()
        with pytest.raises(NodeError, match=r"node tests.bus_helpers:CounterNode \(pid \d+\) exited with code 7"):
            tr.call(COUNTER, "crash", None)
        assert time.monotonic() - t0 < 5.0  # the exit is seen, not the 30 s timeout waited for
    finally:
        tr.close()
        procs.stop()


def test_missing_node_times_out_with_the_command_to_start_it():
    ep = free_loopback_endpoint()
    messages = []
    tr = ZenohTransport(ep, startup_timeout_s=1.5, external_nodes=["navigation"], announce=messages.append,
                        secret_file="/runs/x/bus.secret")
    try:
        with pytest.raises(NodeError, match=r"navigation did not join within 1.5 s.*cosim node NAME --connect"):
            tr.open("run-D", ["navigation"])
    finally:
        tr.close()
    assert messages and f"cosim node navigation --connect {ep} --secret-file /runs/x/bus.secret" in messages[0]


def test_query_pattern_gives_the_same_answers(tmp_path):
    ep = free_loopback_endpoint()
    server = NodeServer(COUNTER, ep, SECRET)
    th = threading.Thread(target=server.serve, daemon=True)
    th.start()
    tr = ZenohTransport(ep, node_timeout_s=2.0, startup_timeout_s=10.0, pattern="query", secret=SECRET)
    try:
        tr.open("run-Q", [COUNTER])
        tr.setup(COUNTER, {"seed": 5})
        got = [tr.step(COUNTER, k, float(k))["total"] for k in range(20)]
    finally:
        tr.close()
        server.stop()
        th.join(5)
    assert [g.hex() for g in got] == [r.hex() for r in _reference_totals(20)]


def test_a_zenoh_config_file_is_used_and_bad_ones_are_named(tmp_path):
    from cosim.bus.zenoh_session import make_zenoh_config
    from cosim.errors import CosimError

    cfg_file = tmp_path / "zenoh.json5"
    cfg_file.write_text('{ mode: "client", transport: { link: { tx: { lease: 12345 } } } }')
    cfg = make_zenoh_config(listen=["tcp/127.0.0.1:0"], config_file=cfg_file)
    get = lambda key: json.loads(cfg.get_json(key))  # noqa: E731
    assert get("transport/link/tx/lease") == 12345  # the file's settings stay
    assert get("mode") == "peer" and get("scouting/multicast/enabled") is False
    assert get("listen/endpoints") == ["tcp/127.0.0.1:0"]
    with pytest.raises(CosimError, match="not found"):
        make_zenoh_config(config_file=tmp_path / "missing.json5")
    bad = tmp_path / "bad.json5"
    bad.write_text("{ this is not json5")
    with pytest.raises(CosimError, match="bad.json5"):
        make_zenoh_config(config_file=bad)


def test_an_endpoint_in_use_is_a_clear_error():
    from cosim.errors import CosimError

    ep = free_loopback_endpoint()
    first = open_session(listen=[ep])
    try:
        tr = ZenohTransport(ep, startup_timeout_s=1.0)
        with pytest.raises(CosimError, match=r"cannot listen on .*the port is in use") as e:
            tr.open("run-P", [COUNTER])
        assert e.value.exit_code == 3 and ".rs" not in str(e.value) and "os error" not in str(e.value)
        tr.close()
    finally:
        first.close()


def test_unknown_node_names_are_refused_with_the_choices():
    from cosim.bus.nodes import make_node
    from cosim.errors import CosimError

    with pytest.raises(CosimError, match="unknown node 'navigaton'.*control.*guidance.*navigation.*sensors"):
        make_node("navigaton")
    with pytest.raises(CosimError, match="cannot load"):
        make_node("tests.bus_helpers:NoSuchNode")


def test_an_external_node_that_dies_is_noticed_without_waiting_for_the_timeout():
    import subprocess
    import sys
    from pathlib import Path

    ep = free_loopback_endpoint()
    root = Path(__file__).resolve().parent.parent
    import os
    proc = subprocess.Popen([sys.executable, "-m", "cosim.cli", "node", COUNTER, "--connect", ep], cwd=root,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env=dict(os.environ, COSIM_BUS_SECRET=SECRET.hex()))
    tr = ZenohTransport(ep, node_timeout_s=30.0, startup_timeout_s=60.0, secret=SECRET)  # no supervisor
    try:
        tr.open("run-X", [COUNTER])
        tr.setup(COUNTER, {"seed": 1})
        assert tr.step(COUNTER, 0, 1.0)["tick"] == 0
        proc.kill()
        t0 = time.monotonic()
        with pytest.raises(NodeError, match=r"CounterNode \(instance \w+\) left the run"):
            tr.step(COUNTER, 1, 1.0)
        assert time.monotonic() - t0 < 5.0  # its liveliness token went, not the 30 s timeout
    finally:
        tr.close()
        proc.kill()
        proc.wait(5)


def test_a_hand_started_node_is_released_when_its_master_goes(served_counter):
    tr, server, ep = served_counter
    assert tr.step(COUNTER, 0, 0.0)["tick"] == 0
    assert server.bound_run == "run-A"
    tr.session.close()  # the master vanishes without closing the run
    deadline = time.monotonic() + 3.0
    while server.bound_run and time.monotonic() < deadline:
        time.sleep(0.05)
    assert server.bound_run == ""
