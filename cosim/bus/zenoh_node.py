"""The node side of the Zenoh transport: :class:`NodeServer` serves one node to the runs whose secret it holds.

A node binds to one run at a time (at its set-up) and answers that run's
calls in order. Every frame it receives must be sealed with the run's secret
(cosim.bus.auth): anything else is dropped and counted, and a run whose secret
the node was not given is refused (said once per run). A hand-started node
serves run after run until stopped (``--once``: one run); for each new run it
re-reads its secret file (or takes the one the master names inside its
``--secret-file`` folder).
"""

from __future__ import annotations

import os
import socket
import sys
import threading
import time
import uuid
from pathlib import Path
from typing import Callable

from cosim.bus import codec
from cosim.bus.auth import (REPLIES, REQUESTS, AuthClock, Opener, Replayed, Sealer, SecretSource, Unauthenticated,
                            unverified_body, zenoh_credentials)
from cosim.bus.messages import (CALL, CLOSE, ERROR, PING, PONG, PROTOCOL_VERSION, REPLY, SETUP, STEP, Envelope,
                                NodeFailure, Ping, Pong)
from cosim.bus.node import Node
from cosim.bus.nodes import make_node, preload_part
from cosim.bus.zenoh_session import node_key, open_session, zenoh_module
from cosim.errors import CosimError, NodeError

#: liveliness tokens: a master per run, a node per process
ALIVE_MASTER = "cosim/alive/master"
ALIVE_NODE = "cosim/alive/node"
#: how many refused runs a node remembers (so it says each one once)
_REFUSED_MEMORY = 64


class NodeServer:
    """Serves one node over Zenoh: binds to one run at a time, answers its calls in order.

    ``secrets``: where the runs' secrets come from (a SecretSource, or the bytes of one run's secret).
    ``once``: exit after the first run closes (child processes of a master, ``cosim node --once``).
    ``parent_pid``: exit when that process is gone (a master that crashed).
    ``zenoh_usrpwd``: log in to Zenoh with the user/password derived from the secret (a master's children).
    """

    def __init__(self, name: str, endpoint: str, secrets: SecretSource | bytes, config_file: str | Path | None = None,
                 once: bool = False, parent_pid: int | None = None, log: Callable[[str], None] | None = None,
                 idle_unbind_s: float = 60.0, node_factory: Callable[[], Node] | None = None,
                 zenoh_usrpwd: bool = False) -> None:
        self.name = name
        self.key = node_key(name)
        self.endpoint = endpoint
        self.config_file = config_file
        self.once = once
        self.parent_pid = parent_pid
        self.log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
        self.idle_unbind_s = idle_unbind_s
        self.node_factory = node_factory or (lambda: make_node(name))
        self.secrets = secrets if isinstance(secrets, SecretSource) else None
        self.zenoh_usrpwd = zenoh_usrpwd
        self._secret: bytes | None = None
        self._opener: Opener | None = None
        self._sealer: Sealer | None = None
        initial = secrets if isinstance(secrets, bytes) else secrets.initial()
        if initial is not None:
            self._use_secret(initial)
        self.instance = uuid.uuid4().hex[:12]
        self.bound_run = ""
        self.node: Node | None = None
        self._setup_reply: Envelope | None = None
        self._last_reply: Envelope | None = None
        self.foreign_dropped = 0
        self.unauthenticated_dropped = 0
        self.replayed_dropped = 0
        self.runs_served = 0
        self._refused_runs: list[str] = []
        self._handle_lock = threading.Lock()
        self._handled = 0
        self._handling_s = 0.0
        self.auth_clock = AuthClock()  # sealing and opening in this run's ticks, timed in place
        self._last_message = time.monotonic()
        self._stop = threading.Event()
        self._wake = threading.Event()
        self._master_gone = False
        self._master_watch = None
        self.session = None

    def _use_secret(self, secret: bytes) -> None:
        self._secret = secret
        self._opener = Opener(secret, REQUESTS)
        self._sealer = Sealer(secret, REPLIES)

    def stop(self) -> None:
        self._stop.set()
        self._wake.set()

    def _parent_gone(self) -> bool:
        if self.parent_pid is None:
            return False
        if os.getppid() != self.parent_pid:
            return True
        try:
            os.kill(self.parent_pid, 0)
        except OSError:
            return True
        return False

    def serve(self) -> int:
        """Run until stopped (or, with ``once``, until the run closes). Returns an exit code."""
        zenoh = zenoh_module()
        usrpwd = None
        if self.zenoh_usrpwd and self._secret is not None:
            user, password = zenoh_credentials(self._secret)
            usrpwd = (user, password, None)
        self.session = open_session(connect=[self.endpoint], config_file=self.config_file, usrpwd=usrpwd)
        try:
            # requests are handled in Zenoh's callback thread (no hand-over to another thread: the fastest
            # round trip); the lock keeps them in order between the subscriber and the queryable
            self.session.declare_subscriber(f"cosim/node/{self.key}/req",
                                            lambda s: self._on_message(s.payload.to_bytes(), None))
            self.session.declare_queryable(f"cosim/node/{self.key}/q",
                                           lambda q: self._on_message(q.payload.to_bytes() if q.payload else b"", q))
            self._pub = self.session.declare_publisher(f"cosim/node/{self.key}/rep",
                                                       congestion_control=zenoh.CongestionControl.BLOCK, express=True)
            self._token = self.session.liveliness().declare_token(f"{ALIVE_NODE}/{self.key}/{self.instance}")
            how = ("one run, then exit" if self.once else
                   "every run that proves its secret, one at a time, until stopped (Ctrl-C; --once: one run)")
            secret = self.secrets.describe() if self.secrets is not None else "the secret it was given"
            self.log(f"node {self.name}: connecting to {self.endpoint}; serves {how}; secret: {secret}; "
                     "waiting for a run")
            while not self._stop.is_set():
                self._wake.wait(0.25)
                self._wake.clear()
                if self._stop.is_set():
                    break
                if self._parent_gone():
                    self.log(f"node {self.name}: the master process is gone; exiting")
                    return 1
                with self._handle_lock:
                    if self.bound_run and self._master_gone:
                        self.log(f"node {self.name}: the master of run {self.bound_run} is gone; released")
                        self._unbind()
                        self._after_run()
                    if self.bound_run and time.monotonic() - self._last_message > self.idle_unbind_s:
                        self.log(f"node {self.name}: run {self.bound_run} silent for {self.idle_unbind_s:g} s; "
                                 "released")
                        self._unbind()
                        self._after_run()
            return 0
        finally:
            self._unbind()
            try:
                self.session.close()
            except Exception:
                pass

    def _after_run(self) -> None:
        if self.once:
            self._stop.set()
        else:
            self.log(f"node {self.name}: waiting for the next run")

    # -- receiving ------------------------------------------------------------
    def _on_message(self, data: bytes, query) -> None:
        with self._handle_lock:
            t0 = time.perf_counter_ns()
            body = self._open(data)  # under the handle lock: the opener's replay windows need no lock of their own
            open_ns = time.perf_counter_ns() - t0
            if body is None:
                return
            self._last_message = time.monotonic()
            try:
                finished = self._handle(body, query, open_ns)
            except Exception as e:  # a reply that could not be sent; the master's timeout names this node
                self.log(f"node {self.name}: could not answer: {type(e).__name__}: {e}")
                return
            self._handled += 1
            self._handling_s += (time.perf_counter_ns() - t0) / 1e9
            if finished:
                self._after_run()

    def _open(self, frame: bytes) -> bytes | None:
        """The body of a frame sealed with the run's secret; None (counted) for anything else."""
        try:
            if self._opener is None:
                raise Unauthenticated("no secret yet")
            return self._opener.open(frame)
        except Replayed:
            self.replayed_dropped += 1
            return None
        except Unauthenticated:
            pass
        hint = _unverified_envelope(frame)
        if not self.bound_run and self.secrets is not None:  # a new run: perhaps a new secret (never mid-run)
            named = hint.payload.secret_file if hint is not None and isinstance(hint.payload, Ping) else ""
            secret = self.secrets.refreshed(named)
            if secret is not None and secret != self._secret:
                self._use_secret(secret)
                try:
                    return self._opener.open(frame)
                except (Unauthenticated, Replayed):
                    pass
        self.unauthenticated_dropped += 1
        if hint is not None and hint.run_id and hint.run_id != self.bound_run \
                and hint.run_id not in self._refused_runs:
            self._refused_runs = (self._refused_runs + [hint.run_id])[-_REFUSED_MEMORY:]
            self.log(f"node {self.name}: refusing run {hint.run_id}: its messages are not sealed with the secret "
                     "this node was given (start the node with that run's --secret-file)")
        return None

    def _watch_master(self, run_id: str) -> None:
        zenoh = zenoh_module()

        def on_change(sample) -> None:
            if sample.kind == zenoh.SampleKind.DELETE:
                self._master_gone = True
                self._wake.set()

        self._master_gone = False
        self._master_watch = self.session.liveliness().declare_subscriber(f"{ALIVE_MASTER}/{run_id}", on_change)

    def _unbind(self) -> None:
        watch, self._master_watch = getattr(self, "_master_watch", None), None
        if watch is not None:
            try:
                watch.undeclare()
            except Exception:
                pass
        self._master_gone = False
        if self.node is not None:
            try:
                self.node.close()
            except Exception:
                pass
        self.node = None
        self.bound_run = ""
        self._setup_reply = None
        self._last_reply = None

    def _reply(self, env: Envelope, query) -> int:
        """Seal and send ``env``; returns the time the sealing took (ns)."""
        body = codec.encode(env)
        sealing = time.perf_counter_ns()
        data = self._sealer.seal(body)
        seal_ns = time.perf_counter_ns() - sealing
        if query is not None:
            query.reply(query.key_expr, data)
            query.drop()
        else:
            self._pub.put(data)
        self._sealer.prepare()  # the next reply's head and tag state, now that nobody waits on this node
        return seal_ns

    def _handle(self, data: bytes, query, open_ns: int = -1) -> bool:
        """Handle one authenticated message (``open_ns``: the time opening it took); True when a run was closed."""
        try:
            env = codec.decode(data)
        except codec.CodecError:
            self.foreign_dropped += 1
            return False
        if not isinstance(env, Envelope) or env.protocol != PROTOCOL_VERSION:
            self.foreign_dropped += 1
            return False
        if env.kind == PING:
            self._reply(Envelope(kind=PONG, node=self.key, run_id=env.run_id, instance=self.instance,
                                 payload=Pong(instance=self.instance, busy_with_run=(
                                     self.bound_run if self.bound_run not in ("", env.run_id) else ""),
                                     pid=os.getpid(), host=socket.gethostname())), query)
            return False
        if env.instance != self.instance:
            return False  # addressed to another process serving the same node name
        if self.bound_run and env.run_id != self.bound_run:
            self.foreign_dropped += 1
            return False
        base = dict(node=self.key, run_id=env.run_id, tick=env.tick, seq=env.seq, instance=self.instance)
        if env.kind == CLOSE:
            closed = bool(self.bound_run)
            if closed:
                mean_us = 1e6 * self._handling_s / max(1, self._handled)
                self.log(f"node {self.name}: run {self.bound_run} closed ({self._handled} messages, "
                         f"{mean_us:.0f} us each to decode, compute, encode and send; dropped so far: "
                         f"{self.unauthenticated_dropped} unsealed or forged, {self.replayed_dropped} replayed)")
                self.log(f"node {self.name}: run {self.bound_run}: {self.auth_clock.describe()}")
                self._handled, self._handling_s, self.auth_clock = 0, 0.0, AuthClock()
                self.runs_served += 1
            self._unbind()
            return closed
        if env.kind == SETUP and self.bound_run == env.run_id and self._setup_reply is not None:
            self._setup_reply.seq = env.seq
            self._reply(self._setup_reply, query)  # a repeated set-up of the same run
            return False
        if self._last_reply is not None and env.seq == self._last_reply.seq:
            self._reply(self._last_reply, query)  # a repeated request: answer it again, do not step twice
            return False
        try:
            if env.kind == SETUP:
                self._unbind()
                self.node = self.node_factory()
                self.bound_run = env.run_id
                self._watch_master(env.run_id)
                self.log(f"node {self.name}: serving run {env.run_id}")
                out = self.node.setup(env.payload)
            elif self.node is None:
                raise NodeError(f"node {self.name}: {env.kind} before setup")
            elif env.kind == STEP:
                out = self.node.step(env.tick, env.payload)
            elif env.kind == CALL:
                out = self.node.call(env.op, env.payload)
            else:
                self.foreign_dropped += 1
                return False
            reply = Envelope(kind=REPLY, payload=out, **base)
        except Exception as e:  # any failure goes back to the master, which names this node
            code = e.exit_code if isinstance(e, CosimError) else 0
            reply = Envelope(kind=ERROR, payload=NodeFailure(type(e).__name__, str(e), code), **base)
            if env.kind == SETUP:
                self._unbind()
        try:
            seal_ns = self._reply(reply, query)
        except codec.CodecError as e:
            seal_ns = self._reply(Envelope(kind=ERROR, payload=NodeFailure("CodecError", str(e), 0), **base), query)
        if env.tick >= 0:  # a frame of the lock step (set-up and discovery are not part of a tick)
            self.auth_clock.add(open_ns, seal_ns)
        if env.kind == SETUP and reply.kind == REPLY:
            self._setup_reply = reply
        self._last_reply = reply
        return False


def _unverified_envelope(frame: bytes) -> Envelope | None:
    """The envelope in a frame that did not verify: read only for its run id and secret-file hint."""
    try:
        env = codec.decode(unverified_body(frame))
    except codec.CodecError:
        return None
    return env if isinstance(env, Envelope) else None


def serve_node(name: str, endpoint: str, secrets: SecretSource | bytes, config_file: str | Path | None = None,
               once: bool = False, parent_pid: int | None = None, zenoh_usrpwd: bool = False) -> int:
    """Serve a node until interrupted (``cosim node NAME --connect ENDPOINT``)."""
    preload_part(name)  # its imports run while the session opens and the master sets up
    server = NodeServer(name, endpoint, secrets, config_file=config_file, once=once, parent_pid=parent_pid,
                        zenoh_usrpwd=zenoh_usrpwd)
    try:
        return server.serve()
    except KeyboardInterrupt:
        return 130
