"""Strangers on a run's bus, run as their own processes by the security tests (not collected by pytest).

    python -m tests.bus_attackers MODE ENDPOINT NODE SECONDS

They know the protocol and read every frame on the network, but not the run's secret:
- impostor: answers every discovery ping for NODE at once with a pong (unsealed, and sealed with a key of its
  own), then answers whatever is addressed to it;
- forger: answers every request to NODE with a reply carrying the request's run id, instance and sequence
  number, and a steering/speed payload of its own (the real node's last reply, altered), unsealed, sealed with
  its own key, and as the real reply's frame with the altered body;
- replayer: records every sealed frame of the run (requests and replies) and sends each again, once, with the
  next request to NODE.
It prints how many frames it sent, then exits after SECONDS.
"""

from __future__ import annotations

import dataclasses
import os
import signal
import sys
import threading
import time

from cosim.bus import codec
from cosim.bus.auth import REPLIES, Sealer, new_secret, unverified_body
from cosim.bus.messages import PING, PONG, REPLY, Envelope, Pong
from cosim.bus.zenoh_session import node_key, open_session


def _envelope(frame: bytes):
    try:
        env = codec.decode(unverified_body(frame))
    except codec.CodecError:
        return None
    return env if isinstance(env, Envelope) else None


def main(mode: str, endpoint: str, node: str, seconds: float) -> int:
    key = node_key(node)
    session = open_session(connect=[endpoint])
    own = Sealer(new_secret(), REPLIES)
    sent = [0]
    lock = threading.Lock()
    last_reply: dict[str, bytes] = {}
    recorded: list[tuple[str, bytes]] = []
    seen = {"req": 0, "rep": 0}
    answered = threading.Event()

    def put(topic: str, data: bytes) -> None:
        session.put(topic, data)
        with lock:
            sent[0] += 1

    def send_both(topic: str, env: Envelope) -> None:
        body = codec.encode(env)
        put(topic, body)            # unsealed
        put(topic, own.seal(body))  # sealed with a key that is not the run's

    def on_request(sample) -> None:
        frame = sample.payload.to_bytes()
        env = _envelope(frame)
        if env is None:
            return
        rep = f"cosim/node/{key}/rep"
        if mode == "impostor":
            if env.kind == PING:
                send_both(rep, Envelope(kind=PONG, node=key, run_id=env.run_id, instance="000000000000",
                                        payload=Pong(instance="000000000000", pid=1, host="impostor")))
                if not answered.is_set():
                    answered.set()
                    print(f"answered a ping of run {env.run_id}", flush=True)
            elif env.instance == "000000000000":
                send_both(rep, Envelope(kind=REPLY, node=key, run_id=env.run_id, tick=env.tick, seq=env.seq,
                                        instance=env.instance, payload=None))
        elif mode == "forger" and env.kind != PING:
            real = last_reply.get("frame")
            payload = None
            if real is not None:
                old = _envelope(real)
                payload = old.payload if old is not None else None
                if dataclasses.is_dataclass(payload) and hasattr(payload, "steer_rate_cmd"):
                    payload = dataclasses.replace(payload, steer_rate_cmd=0.5, v_cmd=0.1)
            forged = Envelope(kind=REPLY, node=key, run_id=env.run_id, tick=env.tick, seq=env.seq,
                              instance=env.instance, payload=payload)
            send_both(rep, forged)
            if real is not None:  # the real reply's header and tag over a body of the forger's
                put(rep, real[:len(real) - len(unverified_body(real))] + codec.encode(forged))
        elif mode == "replayer":
            with lock:
                old, recorded[:] = list(recorded), []
            for topic, data in old:
                put(topic, data)

    def on_frame(sample) -> None:
        topic = str(sample.key_expr)
        frame = sample.payload.to_bytes()
        if topic.endswith("/rep"):
            last_reply["frame"] = frame
            seen["rep"] += 1
        else:
            seen["req"] += 1
        if mode == "replayer":
            with lock:
                if len(recorded) < 200:
                    recorded.append((topic, frame))

    session.declare_subscriber(f"cosim/node/{key}/req", on_request)
    session.declare_subscriber("cosim/node/*/rep", on_frame)
    if mode == "replayer":
        session.declare_subscriber("cosim/node/*/req", on_frame)
    print(f"{mode} on {endpoint} for {node}", flush=True)
    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    done.wait(seconds)
    print(f"sent {sent[0]} (saw {seen['req']} requests, {seen['rep']} replies of others)", flush=True)
    os._exit(0)  # without waiting for Zenoh's threads


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2], sys.argv[3], float(sys.argv[4])))
