"""Bus authentication: sealed frames, replays, secret files, and strangers on a real run's bus."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cosim.bus.auth import (FRAME_OVERHEAD, MAGIC, REPLIES, REQUESTS, SECRET_FILE_NAME, AuthClock, Opener, Replayed,
                            Sealer, SecretError, SecretSource, Unauthenticated, new_secret, read_secret_file,
                            write_secret_file)
from cosim.bus.zenoh_session import connect_endpoints, free_loopback_endpoint
from cosim.master import run_scenario
from cosim.scenario import load_scenario, scenario_folder
from tests.test_master_loop import ROOT, quick, scenario_copy


def test_a_sealed_frame_opens_once_and_a_changed_one_never():
    secret = new_secret()
    sealer, opener = Sealer(secret, REQUESTS), Opener(secret, REQUESTS)
    frames = [sealer.seal(f"body {i}".encode()) for i in range(5)]
    assert opener.open(frames[0]) == b"body 0"
    with pytest.raises(Replayed):
        opener.open(frames[0])  # the same frame again
    assert opener.open(frames[3]) == b"body 3" and opener.open(frames[1]) == b"body 1"  # reordered: fine
    with pytest.raises(Replayed):
        opener.open(frames[3])
    tampered = frames[4][:-1] + bytes([frames[4][-1] ^ 1])
    with pytest.raises(Unauthenticated):
        opener.open(tampered)
    with pytest.raises(Unauthenticated):
        Opener(new_secret(), REQUESTS).open(frames[4])  # another run's secret
    with pytest.raises(Unauthenticated):
        Opener(secret, REPLIES).open(frames[4])  # a request reflected back as a reply
    with pytest.raises(Unauthenticated):
        opener.open(b"body 4")  # not sealed at all
    assert opener.open(frames[4]) == b"body 4"  # none of that used up the genuine frame
    # a frame older than the replay window is refused even if never seen
    late = [sealer.seal(b"x") for _ in range(70)]
    for f in late[1:]:
        opener.open(f)
    with pytest.raises(Replayed):
        opener.open(late[0])


def test_every_byte_of_a_frame_is_covered_by_its_keyed_blake2b_tag():
    secret = new_secret()
    sealer = Sealer(secret, REQUESTS)
    frame = sealer.seal(b"steer 0.1 speed 3.0")
    # the tag: keyed BLAKE2b (16 bytes) over everything before it, keyed per direction from the secret
    key = hashlib.blake2b(REQUESTS, key=secret, digest_size=32).digest()
    assert frame[-16:] == hashlib.blake2b(frame[:-16], key=key, digest_size=16).digest()
    assert frame[:4] == MAGIC and frame[4:12] == sealer.sender and frame[20:-16] == b"steer 0.1 speed 3.0"
    for i in range(len(frame)):  # magic, sender, counter, body, tag: one flipped bit anywhere is refused
        changed = bytearray(frame)
        changed[i] ^= 0x10
        with pytest.raises(Unauthenticated):
            Opener(secret, REQUESTS).open(bytes(changed))
    for cut in (frame[:-1], frame[1:], frame[:FRAME_OVERHEAD - 1], frame[-16:], b""):
        with pytest.raises(Unauthenticated):
            Opener(secret, REQUESTS).open(cut)
    assert Opener(secret, REQUESTS).open(frame) == b"steer 0.1 speed 3.0"
    # the replies' key is another one: the same body and counter give another tag
    assert Sealer(secret, REPLIES).seal(b"x")[-16:] != Sealer(secret, REQUESTS).seal(b"x")[-16:]


def test_the_auth_clock_counts_only_frames_of_the_ticks():
    clock = AuthClock()
    clock.add(open_ns=12_000, seal_ns=4_000)
    clock.add(open_ns=8_000)
    clock.add(seal_ns=2_000)
    assert clock.to_json() == {"opened": 2, "open_us_each": 10.0, "sealed": 2, "seal_us_each": 3.0,
                               "total_us": 26.0}
    assert clock.describe() == ("authentication in the ticks: 2 frames opened, 10.00 us each; 2 sealed, "
                                "3.00 us each; 26.0 us in all")


def test_secret_files_are_private_and_checked(tmp_path):
    secret = new_secret()
    path = write_secret_file(tmp_path, secret)
    assert path.name == SECRET_FILE_NAME and (path.stat().st_mode & 0o777) == 0o600
    assert read_secret_file(path) == secret
    os.chmod(path, 0o644)
    with pytest.raises(SecretError, match=r"can be read by others \(mode 644\).*chmod 600"):
        read_secret_file(path)
    (tmp_path / "bad").write_text("not hex")
    os.chmod(tmp_path / "bad", 0o600)
    with pytest.raises(SecretError, match="not a bus secret"):
        read_secret_file(tmp_path / "bad")
    with pytest.raises(SecretError, match="no bus secret: give --secret-file"):
        SecretSource(None, None)


def test_a_folder_source_takes_only_private_secret_files_inside_it(tmp_path):
    runs = tmp_path / "runs"
    (runs / "a").mkdir(parents=True)
    source = SecretSource(runs)
    assert source.initial() is None
    s1 = new_secret()
    f1 = write_secret_file(runs / "a", s1)
    assert source.refreshed(str(f1)) == s1
    assert source.refreshed(str(f1)) is None  # unchanged: nothing new to try
    outside = write_secret_file(tmp_path, new_secret())
    assert source.refreshed(str(outside)) is None  # a file a master names outside the folder
    (runs / "b").mkdir()
    other = runs / "b" / "notes.txt"
    other.write_text(new_secret().hex())
    os.chmod(other, 0o600)
    assert source.refreshed(str(other)) is None  # not a bus.secret
    f2 = write_secret_file(runs / "b", new_secret())
    os.chmod(f2, 0o640)
    assert source.refreshed(str(f2)) is None  # readable by its group: refused


def test_the_hint_names_addresses_a_node_can_connect_to():
    assert connect_endpoints("tcp/127.0.0.1:7447") == ["tcp/127.0.0.1:7447"]
    where = connect_endpoints("tcp/0.0.0.0:7447")
    assert where[0].endswith(":7447") and not any("0.0.0.0" in w for w in where)
    assert where[-1] == "tcp/127.0.0.1:7447"


def _start(args: list[str], env: dict | None = None) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, *args], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, env=dict(os.environ, **(env or {})))


def _first_line(p: subprocess.Popen, timeout_s: float) -> str:
    """The first line a process prints (it says it is listening), waiting at most timeout_s."""
    import select

    ready, _, _ = select.select([p.stdout], [], [], timeout_s)
    return p.stdout.readline() if ready else ""


def test_an_impostor_a_forger_and_a_replayer_do_not_change_the_log(tmp_path):
    """Three strangers that read every frame (but not the secret) attack the control node of a real run."""
    ep = free_loopback_endpoint()
    scn = scenario_copy(tmp_path, "track_basic", transport={"endpoint": ep, "external_nodes": ["control"]})
    runs = tmp_path / "runs"
    runs.mkdir()
    ticks = 150
    attackers = {mode: _start(["-m", "tests.bus_attackers", mode, ep, "control", "80"])
                 for mode in ("impostor", "forger", "replayer")}
    # a control node given another run's secret: it must refuse this run
    wrong = _start(["-m", "cosim.cli", "node", "control", "--connect", ep, "--once"],
                   env={"COSIM_BUS_SECRET": new_secret().hex()})
    started: dict[str, subprocess.Popen] = {}

    def start_the_real_node_once_the_impostor_answered():
        # the real control node, started by hand, follows the secrets the masters name under runs/; it comes
        # after the impostor's first pong, so discovery surely met the impostor (its pong must be refused)
        _first_line(attackers["impostor"], timeout_s=120.0)
        started["hand"] = _start(["-m", "cosim.cli", "node", "control", "--connect", ep, "--secret-file", str(runs)])
    import threading
    starter = threading.Thread(target=start_the_real_node_once_the_impostor_answered, daemon=True)
    try:
        ready = {mode: _first_line(p, timeout_s=60.0) for mode, p in attackers.items()}
        assert all(f"{mode} on {ep}" in line for mode, line in ready.items()), ready  # the strangers are there first
        starter.start()
        res = run_scenario(load_scenario(scn), scenario_folder(scn),
                           quick(transport="zenoh", out=runs / "attacked", max_ticks=ticks))
        ref = run_scenario(load_scenario(scn), scenario_folder(scn),
                           quick(transport="inprocess", out=tmp_path / "ref", max_ticks=ticks))
    finally:
        if starter.is_alive():
            starter.join(timeout=130.0)
        procs = {**attackers, **started, "wrong": wrong}
        for p in procs.values():
            p.terminate()
        outputs = {name: p.communicate(timeout=20)[0] for name, p in procs.items()}
    assert (runs / "attacked" / "log.csv").read_bytes() == (tmp_path / "ref" / "log.csv").read_bytes()
    s = res.summary
    assert s["ticks"] == ticks
    hand_instance = s["transport_detail"]["instances"]["control"]
    assert hand_instance != "000000000000"
    assert f"node control: serving run {s['bus_run_id']}" in outputs["hand"]
    assert f"refusing run {s['bus_run_id']}" in outputs["wrong"]
    assert "serving run" not in outputs["wrong"]
    sent = {mode: int(outputs[mode].rsplit("sent ", 1)[1].split()[0]) for mode in attackers}
    # each stranger really attacked: the impostor answered discovery before the real node was there (its
    # pongs were refused: the run waited for the real one), the forger and the replayer sent frames every tick
    assert sent["impostor"] >= 2 and sent["forger"] > 3 * ticks and sent["replayer"] > ticks, outputs
    # every forged frame was dropped and counted (the replayed requests reach no node over this link)
    assert s["bus"]["unauthenticated_dropped"] > 2 * ticks
    assert s["bus"]["foreign_dropped"] == 0 and s["bus"]["stale_dropped"] == 0
    assert not (runs / "attacked" / SECRET_FILE_NAME).exists()  # removed with the run


def test_a_run_of_child_nodes_also_requires_zenohs_login(tmp_path):
    """With every node a child, a stranger without the run's Zenoh password does not even get on the link."""
    ep = free_loopback_endpoint()
    scn = scenario_copy(tmp_path, "track_basic", transport={"endpoint": ep})
    attacker = _start(["-m", "tests.bus_attackers", "impostor", ep, "control", "40"])
    try:
        time.sleep(1.5)
        res = run_scenario(load_scenario(scn), scenario_folder(scn),
                           quick(transport="zenoh", out=tmp_path / "run", max_ticks=30))
    finally:
        attacker.terminate()
        out = attacker.communicate(timeout=20)[0]
    assert res.summary["transport_detail"]["zenoh_usrpwd"] is True
    assert res.summary["transport_detail"]["endpoint"] == ep
    assert "sent 0" in out  # it never saw a single ping
    assert res.summary["bus"]["unauthenticated_dropped"] == 0
    log = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert log["ticks"] == 30
    # sealing and opening were timed in place, for the frames of the ticks only: one request to each of
    # sensors, navigation and control per tick, and one reply from each
    auth = log["transport_detail"]["auth"]
    assert auth["sealed"] == auth["opened"] == 3 * 30 and 0 < auth["seal_us_each"] and 0 < auth["open_us_each"]
    for node in ("sensors", "navigation", "control"):
        text = (tmp_path / "run" / "nodes" / f"node_{node}.log").read_text()
        assert "authentication in the ticks: 30 frames opened, " in text and "; 30 sealed, " in text, text


def test_replayed_frames_are_dropped_by_the_master_and_by_the_node():
    """Genuine frames of a run, captured on the wire and sent again, change nothing on either side."""
    import threading

    from cosim.bus.zenoh_bus import ZenohTransport
    from cosim.bus.zenoh_node import NodeServer
    from cosim.bus.zenoh_session import open_session
    from tests.test_bus_lockstep import COUNTER, _reference_totals

    secret = new_secret()
    ep = free_loopback_endpoint()
    server = NodeServer(COUNTER, ep, secret)
    replies: list[bytes] = []
    real_reply = server._reply

    def tap(env, query):  # what an eavesdropper on the node's link sees: the sealed frames it sends
        seal_ns = real_reply(env, query)
        replies.append(server._sealer._last_frame)
        return seal_ns
    th = threading.Thread(target=server.serve, daemon=True)
    th.start()
    tr = ZenohTransport(ep, node_timeout_s=2.0, startup_timeout_s=10.0, secret=secret)
    seen: set[bytes] = set()
    second_arrivals: list[bytes] = []  # frames the master got a second time: the replays that reached it
    real_on_sample = tr._on_sample

    def count_arrivals(sample):  # set before open(), so the subscriber and the query replies both pass here
        frame = sample.payload.to_bytes()
        (second_arrivals.append(frame) if frame in seen else seen.add(frame))
        real_on_sample(sample)
    tr._on_sample = count_arrivals
    requests: list[bytes] = []
    rogue = open_session(connect=[ep])
    try:
        tr.open("run-R", [COUNTER])
        tr.setup(COUNTER, {"seed": 5})
        rogue.declare_subscriber("cosim/node/**/req", lambda sample: requests.append(sample.payload.to_bytes()))
        time.sleep(0.3)
        ref = _reference_totals(20)
        server._reply = tap
        for k in range(10):
            assert tr.step(COUNTER, k, float(k))["total"] == ref[k]
        import zenoh
        for frame in replies:  # the node's old replies, again, to the master, just before each call
            # BLOCK: on a busy machine Zenoh's default (drop) could lose a frame, which would prove nothing
            rogue.put("cosim/node/tests.bus_helpers.CounterNode/rep", frame,
                      congestion_control=zenoh.CongestionControl.BLOCK)
        deadline = time.monotonic() + 30.0
        while len(second_arrivals) < len(replies) and time.monotonic() < deadline:
            time.sleep(0.05)
        replays_arrived = len(second_arrivals)
        old_requests = list(requests)
        for frame in old_requests:  # the master's old requests, again, to the node: it must not step twice
            server._on_message(frame, None)
        for k in range(10, 20):
            assert tr.step(COUNTER, k, float(k))["total"] == ref[k]
    finally:
        rogue.close()
        tr.close()
        server.stop()
        th.join(5)
    assert len(replies) == 20  # the tap stays on for the last ten calls
    # the eavesdropper's subscription may take a few calls to reach the link on a busy machine, and its
    # deliveries may lag behind the calls: what counts is that it caught some requests to replay
    assert len(old_requests) >= 1
    # every replay that reached the master was dropped as one (Zenoh may still lose a put on a busy machine,
    # which proves nothing either way: the count is of the replays that arrived, and most must have)
    assert replays_arrived >= 5, replays_arrived
    assert tr.counters.replayed_dropped == len(second_arrivals) and tr.counters.stale_dropped == 0
    assert server.replayed_dropped == len(old_requests)


def test_a_node_without_a_secret_refuses_to_start_and_says_how_to_get_one():
    env = {k: v for k, v in os.environ.items() if k != "COSIM_BUS_SECRET"}
    r = subprocess.run([sys.executable, "-m", "cosim.cli", "node", "control", "--connect", free_loopback_endpoint()],
                       cwd=ROOT, capture_output=True, text=True, env=env, timeout=60)
    assert r.returncode == 2
    assert "no bus secret: give --secret-file" in r.stderr and "COSIM_BUS_SECRET" in r.stderr
    assert "Traceback" not in r.stderr
