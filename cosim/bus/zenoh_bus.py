"""The Zenoh transport: master side (:class:`ZenohTransport`) and node side (:func:`serve_node`).

Topology: Zenoh peer mode, multicast scouting off, explicit endpoints. The
master listens on ``transport.endpoint`` (loopback by default); each node
connects to it. Key expressions, per node name N:

    cosim/node/N/req   master -> nodes   (pub/sub pattern: ping, setup, step, call, close)
    cosim/node/N/rep   nodes  -> master  (replies, pongs)
    cosim/node/N/q     queryable          (query pattern: the same envelopes via session.get)

Every envelope carries the run id, tick and a sequence number; a node binds
to one run at setup and drops other runs' messages, the master drops replies
of other runs or earlier calls, and both count what they dropped. Every frame
is sealed with the run's secret (cosim.bus.auth): the master binds only nodes
whose pong proves the secret, and drops (and counts) anything unsealed,
forged or replayed. The node side is cosim.bus.zenoh_node.
"""

from __future__ import annotations

import contextlib
import math
import os
import queue
import sys
import threading
import time
from pathlib import Path
from typing import Any, Callable, Iterable

from cosim.bus import codec
from cosim.bus.auth import (REPLIES, REQUESTS, SECRET_ENV, AuthClock, Opener, Replayed, Sealer, Unauthenticated,
                            new_secret, zenoh_credentials)
from cosim.bus.messages import CALL, CLOSE, ERROR, PING, PONG, SETUP, STEP, Envelope, NodeFailure, Ping, Pong
from cosim.bus.transport import Transport, tick_label
from cosim.bus.zenoh_node import ALIVE_MASTER, ALIVE_NODE
from cosim.bus.zenoh_session import (EndpointInUseError, connect_endpoints, free_loopback_endpoint, node_key,
                                     open_session, zenoh_module)
from cosim.errors import CosimError, NodeError

PUBSUB = "pubsub"
QUERY = "query"
#: Chosen by benchmarks/bus_pattern.py: the pattern with the lower p99 round trip.
DEFAULT_PATTERN = PUBSUB

#: How often the master re-sends its discovery ping while waiting for nodes.
PING_PERIOD_S = 0.1
#: discovery pings again at once on news (a pong, a node's token), but never more often than this
MIN_PING_GAP_S = 0.01
#: Slice of a wait between two supervision checks (child processes alive?).
POLL_SLICE_S = 0.1


class RemoteNodeError(NodeError):
    """A node raised; carries the remote error's exit code when it was a user-facing error."""

    def __init__(self, message: str, exit_code: int = 0) -> None:
        super().__init__(message)
        if exit_code:
            self.exit_code = exit_code


#: how many other loopback ports the master tries when the one it picked is taken meanwhile
PORT_RETRIES = 8


def _failure_error(name: str, what: str, f: NodeFailure) -> RemoteNodeError:
    return RemoteNodeError(f"node {name} failed in {what}: {f.error_type}: {f.message}", f.exit_code)


class ZenohTransport(Transport):
    """Master side over Zenoh. ``supervisor()`` is called between wait slices and every tick, and raises if a
    child died.

    ``secret``: the run's bus secret (None: a fresh one); ``secret_file``: where hand-started nodes read it
    (named in the start-up hint and in the discovery call). ``choose_port``: the endpoint is a loopback port of
    our own choosing: when it is taken, another is tried (the nodes learn it from ``on_listening``).
    ``usrpwd_file``: also require Zenoh's user/password (derived from the secret), checked against this
    dictionary file (only for runs whose nodes are all our children: they know the secret at start).
    """

    kind = "zenoh"

    def __init__(self, endpoint: str, config_file: str | None = None, node_timeout_s: float = 5.0,
                 startup_timeout_s: float = 60.0, pattern: str = DEFAULT_PATTERN,
                 supervisor: Callable[[], None] | None = None, external_nodes: Iterable[str] = (),
                 announce: Callable[[str], None] | None = None, secret: bytes | None = None,
                 secret_file: Path | None = None, choose_port: bool = False,
                 on_listening: Callable[[str], None] | None = None, usrpwd_file: Path | None = None) -> None:
        super().__init__()
        self.secret = secret if secret is not None else new_secret()
        self.secret_file = Path(secret_file) if secret_file else None
        self._sealer = Sealer(self.secret, REQUESTS)
        self._opener = Opener(self.secret, REPLIES)
        self.auth_clock = AuthClock()  # sealing and opening in the ticks, timed in place (transport_detail.auth)
        self.counters.authenticated = True
        self.choose_port = choose_port
        self.on_listening = on_listening or (lambda endpoint: None)
        self.usrpwd_file = Path(usrpwd_file) if usrpwd_file else None
        if pattern not in (PUBSUB, QUERY):
            raise CosimError(f"unknown bus pattern {pattern!r}: use {PUBSUB!r} or {QUERY!r}")
        self.endpoint = endpoint
        self.config_file = config_file
        self.node_timeout_s = node_timeout_s
        self.startup_timeout_s = startup_timeout_s
        self.pattern = pattern
        self.supervisor = supervisor or (lambda: None)
        self.external_nodes = set(external_nodes)
        self.announce = announce or (lambda msg: print(msg, file=sys.stderr, flush=True))
        self.session = None
        self._pubs: dict[str, Any] = {}
        self._instances: dict[str, str] = {}
        self._pongs: dict[str, dict[str, Pong]] = {}
        self._replies: queue.SimpleQueue = queue.SimpleQueue()
        self._lock = threading.Lock()
        #: the replies awaited, by (node, instance, seq): one in the lock step, several for the set-ups sent at once
        self._pending: set[tuple[str, str, int]] = set()
        self._seq = 0
        self._sub = None
        self._closed = False
        self._last_decode_error = ""
        self._gone: dict[str, str] = {}
        self._news = threading.Event()  # a pong or a node's liveliness token came: discovery looks again at once
        self._token_at: dict[str, float] = {}  # node key -> when its last liveliness token appeared
        self._node_keys: frozenset[str] = frozenset()

    # -- receiving ----------------------------------------------------------
    def _on_sample(self, sample) -> None:
        frame = sample.payload.to_bytes()
        with self._lock:  # Zenoh may call this from several threads: the opener's replay windows are shared
            opening = time.perf_counter_ns()
            try:
                body = self._opener.open(frame)
            except Unauthenticated:
                self.counters.unauthenticated_dropped += 1
                return
            except Replayed:
                self.counters.replayed_dropped += 1
                return
            open_ns = time.perf_counter_ns() - opening
        try:
            env = codec.decode(body)
        except codec.CodecError as e:
            self._undecodable(e)
            return
        self._accept(env, open_ns)

    def _on_liveliness(self, sample) -> None:
        zenoh = zenoh_module()
        parts = str(sample.key_expr).split("/")
        key, instance = parts[-2], parts[-1]
        if sample.kind != zenoh.SampleKind.DELETE:
            if key in self._node_keys:  # only this run's nodes (a stranger's tokens are not kept)
                self._token_at[key] = time.monotonic()
                self._news.set()  # a node came up: ping it now rather than at the next period
            return
        with self._lock:
            for name, inst in self._instances.items():
                if inst == instance and node_key(name) == key:
                    self._gone[name] = instance

    def _check_nodes(self) -> None:
        """Raise NodeError when a node of this run left the network (its process ended or its link dropped)."""
        self.supervisor()
        if self._gone:
            # a child process that exited says more (its exit code): give its exit a moment to show
            for _ in range(4):
                time.sleep(0.05)
                self.supervisor()
            name, instance = next(iter(self._gone.items()))
            raise NodeError(f"node {name} (instance {instance}) left the run: its process ended or its network "
                            f"link to {self.endpoint} dropped")

    def check_alive(self) -> None:
        if self.session is not None and not self._closed:
            self._check_nodes()

    def _undecodable(self, e: Exception) -> None:
        with self._lock:
            self.counters.foreign_dropped += 1
            self._last_decode_error = str(e)

    def _accept(self, env: Any, open_ns: int = -1) -> None:
        with self._lock:
            self.counters.messages_received += 1
            if not isinstance(env, Envelope):
                self.counters.foreign_dropped += 1
                return
            if env.tick >= 0:  # a frame of the lock step
                self.auth_clock.add(open_ns=open_ns)
            if env.kind == PONG:
                if isinstance(env.payload, Pong) and env.run_id == self.run_id:
                    self._pongs.setdefault(env.node, {})[env.payload.instance] = env.payload
                    self._news.set()
                elif env.run_id != self.run_id:
                    self.counters.foreign_dropped += 1
                return
            if env.run_id != self.run_id:
                self.counters.foreign_dropped += 1
                return
            key = (env.node, env.instance, env.seq)
            if key not in self._pending:
                self.counters.stale_dropped += 1
                return
            self._pending.discard(key)
        self._replies.put(env)

    # -- lifecycle ----------------------------------------------------------
    def open(self, run_id: str, names: Iterable[str], first: Iterable[str] | None = None) -> None:
        zenoh = zenoh_module()
        self.run_id = run_id
        names = list(names)
        self._node_keys = frozenset(node_key(n) for n in names)
        self.session = self._listen()
        self.on_listening(self.endpoint)  # the child node processes start
        self._sub = self.session.declare_subscriber("cosim/node/*/rep", self._on_sample)
        # liveliness: nodes see this run's master go, the master sees a node's process or link go
        self._token = self.session.liveliness().declare_token(f"{ALIVE_MASTER}/{self.run_id}")
        self._alive_sub = self.session.liveliness().declare_subscriber(f"{ALIVE_NODE}/**", self._on_liveliness)
        for name in names:
            self._pubs[name] = self.session.declare_publisher(
                f"cosim/node/{node_key(name)}/req", congestion_control=zenoh.CongestionControl.BLOCK, express=True)
        self._discover(names if first is None else [n for n in names if n in set(first)])

    def _listen(self):
        """The master's session, listening on the endpoint (or, when ours to choose, another free loopback port:
        two runs started together may pick the same one, and only the bind tells)."""
        usrpwd = None
        if self.usrpwd_file is not None:
            user, password = zenoh_credentials(self.secret)
            self.usrpwd_file.parent.mkdir(parents=True, exist_ok=True)
            fd = os.open(self.usrpwd_file, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
            with os.fdopen(fd, "w") as f:
                f.write(f"{user}:{password}\n")
            usrpwd = (user, password, str(self.usrpwd_file))
        for attempt in range(PORT_RETRIES + 1):
            try:
                return open_session(listen=[self.endpoint], config_file=self.config_file, usrpwd=usrpwd)
            except EndpointInUseError:
                if not self.choose_port or attempt == PORT_RETRIES:
                    raise
                taken, self.endpoint = self.endpoint, free_loopback_endpoint()
                if attempt == 0:
                    print(f"note: {taken} is in use (another run?); this run's nodes use {self.endpoint}",
                          file=sys.stderr, flush=True)

    def _start_hint(self, names: list[str]) -> str:
        """How to start the missing nodes by hand: addresses that work from another terminal or machine."""
        where = connect_endpoints(self.endpoint)
        secret = (f" --secret-file {self.secret_file}" if self.secret_file else "")
        cmds = "; ".join(f"`cosim node {n} --connect {where[0]}{secret}`" for n in names)
        also = f" (or --connect {' / '.join(where[1:])})" if len(where) > 1 else ""
        env = (f". Another machine needs a copy of {self.secret_file} (keep it private: mode 600), or "
               f"{SECRET_ENV} set to its content" if self.secret_file else "")
        return f"start them with {cmds}{also}{env}"

    def _discover(self, names: list[str]) -> None:
        deadline = time.monotonic() + self.startup_timeout_s
        announced = False
        last_round, pinged = 0.0, {}
        external_announce_at = time.monotonic() + 1.0
        while True:
            missing = []
            with self._lock:
                for name in names:
                    if name in self._instances:
                        continue
                    free = sorted(i for i, p in self._pongs.get(node_key(name), {}).items() if not p.busy_with_run)
                    if free:
                        self._instances[name] = free[0]
                    else:
                        missing.append(name)
            if not missing:
                return
            ext = [n for n in missing if n in self.external_nodes]
            if ext and not announced and time.monotonic() >= external_announce_at:
                self.announce(f"waiting for nodes {', '.join(ext)}: {self._start_hint(ext)}")
                announced = True
            if time.monotonic() > deadline:
                busy = [n for n in missing if self._pongs.get(node_key(n))]
                hint = (f"; {', '.join(busy)} answered but are busy with another run" if busy else "")
                raise NodeError(
                    f"node(s) {', '.join(missing)} did not join within {self.startup_timeout_s:g} s on "
                    f"{self.endpoint}{hint}. Start a missing node with `cosim node NAME --connect "
                    f"{connect_endpoints(self.endpoint)[0]}"
                    f"{f' --secret-file {self.secret_file}' if self.secret_file else ''}` "
                    "or check the endpoint and firewall")
            self._check_nodes()
            self._news.clear()
            time.sleep(max(0.0, last_round + MIN_PING_GAP_S - time.monotonic()))  # news wakes it, at a bounded rate
            last_round = now = time.monotonic()
            for name in missing:
                # a node is pinged every period, and at once when its token shows it came up since its last ping
                sent = pinged.get(name, -math.inf)
                if now - sent >= PING_PERIOD_S or self._token_at.get(node_key(name), -math.inf) > sent:
                    pinged[name] = now
                    self._send(name, Envelope(kind=PING, node=node_key(name), run_id=self.run_id,
                                              payload=Ping(secret_file=str(self.secret_file or ""))))
            self._news.wait(PING_PERIOD_S)

    def _send(self, name: str, env: Envelope) -> None:
        self._pubs[name].put(self._sealer.seal(codec.encode(env)))
        with self._lock:
            self.counters.messages_sent += 1

    def _request(self, name: str, kind: str, tick: int, payload: Any, op: str = "", timeout_s: float | None = None,
                 what: str = "") -> Any:
        key = self._send_request(name, kind, tick, payload, op, timeout_s)
        return self._await_replies({key: (name, what or kind)}, timeout_s or self.node_timeout_s)[key]

    def _send_request(self, name: str, kind: str, tick: int, payload: Any, op: str = "",
                      timeout_s: float | None = None) -> tuple[str, str, int]:
        """Seal and send one request; returns the key its reply is awaited by."""
        if self.session is None or self._closed:
            raise NodeError(f"node {name}: the Zenoh transport is not open")
        if name not in self._instances:
            if name not in self._pubs:
                raise NodeError(f"node {name} is not part of this run")
            self._discover([name])  # a node not waited for at open (see Transport.open)
        instance = self._instances[name]
        with self._lock:
            self._seq += 1
            seq = self._seq
            key = (node_key(name), instance, seq)
            self._pending.add(key)
        env = Envelope(kind=kind, node=node_key(name), run_id=self.run_id, tick=tick, seq=seq, instance=instance,
                       op=op, payload=payload)
        body = codec.encode(env)
        sealing = time.perf_counter_ns()
        data = self._sealer.seal(body)
        seal_ns = time.perf_counter_ns() - sealing
        if self.pattern == PUBSUB:
            self._pubs[name].put(data)
        else:
            self.session.get(f"cosim/node/{node_key(name)}/q", self._on_reply, payload=data,
                             timeout=timeout_s or self.node_timeout_s)
        self._sealer.prepare()  # the next request's head and tag state, while the node works on this one
        with self._lock:
            self.counters.messages_sent += 1
            if tick >= 0:
                self.auth_clock.add(seal_ns=seal_ns)
        return key

    def _await_replies(self, awaited: dict[tuple[str, str, int], tuple[str, str]], timeout_s: float) -> dict:
        """The payloads of the replies ``awaited`` ({key: (node name, what it was asked)}), by key. A node that
        answers with an error, or not within ``timeout_s``, raises; the replies still awaited then count as
        stale when they come."""
        got: dict[tuple[str, str, int], Any] = {}
        deadline = time.monotonic() + timeout_s
        try:
            while len(got) < len(awaited):
                remaining = deadline - time.monotonic()
                try:
                    reply = self._replies.get(timeout=max(0.0, min(POLL_SLICE_S, remaining)))
                except queue.Empty:
                    self._check_nodes()
                    if time.monotonic() >= deadline:
                        name, what = next(v for k, v in awaited.items() if k not in got)
                        extra = (f"; a message could not be decoded: {self._last_decode_error}"
                                 if self._last_decode_error else "")
                        raise NodeError(f"node {name} did not answer {what} within {timeout_s:g} s "
                                        f"(transport.node_timeout_s){extra}") from None
                    continue
                key = (reply.node, reply.instance, reply.seq)
                if key not in awaited:  # awaited by an earlier call that gave up on it: late
                    with self._lock:
                        self.counters.stale_dropped += 1
                    continue
                if reply.kind == ERROR:
                    raise _failure_error(awaited[key][0], awaited[key][1], reply.payload)
                got[key] = reply.payload
        finally:
            with self._lock:
                self._pending.difference_update(awaited)
        return got

    def _on_reply(self, reply) -> None:
        if reply.ok is not None:
            self._on_sample(reply.ok)

    @contextlib.contextmanager
    def _sending(self):
        """Collects the keys of the requests sent in the block (the master's own work may run there too);
        when the block raises, their replies, should they come, are stale."""
        sent: list = []
        try:
            yield sent
        except BaseException:
            with self._lock:
                self._pending.difference_update(sent)
            raise

    def setup(self, name: str, config: Any) -> Any:
        return self.setup_many({name: config})[name]

    def setup_many(self, configs: dict[str, Any],
                   while_nodes_work: Callable[[], None] | None = None) -> dict[str, Any]:
        """Every node's set-up sent at once, ``while_nodes_work`` run, then their replies collected: the nodes
        set up side by side, and alongside the master's own work."""
        # set-up may load a map, plan or tune: allow it the start-up time, not just a tick's timeout
        timeout_s = max(self.node_timeout_s, self.startup_timeout_s)
        self._discover([name for name in configs if name not in self._instances])
        with self._sending() as sent:
            for name, config in configs.items():
                sent.append(self._send_request(name, SETUP, -1, config, timeout_s=timeout_s))
            if while_nodes_work is not None:
                while_nodes_work()
        keys = dict(zip(configs, sent))
        got = self._await_replies({key: (name, "setup") for name, key in keys.items()}, timeout_s)
        return {name: got[key] for name, key in keys.items()}

    def setup_and_step(self, name: str, config: Any, tick: int, inputs: Any, timeout_s: float | None = None,
                       while_node_works: Callable[[], None] | None = None) -> tuple[Any, Any]:
        """The set-up and the call sent back to back (the node answers them in order), ``while_node_works``
        run, then both replies collected."""
        setup_timeout_s = max(self.node_timeout_s, self.startup_timeout_s)
        with self._sending() as sent:
            sent.append(self._send_request(name, SETUP, -1, config, timeout_s=setup_timeout_s))
            sent.append(self._send_request(name, STEP, tick, inputs, timeout_s=timeout_s))
            if while_node_works is not None:
                while_node_works()
        setup_key, step_key = sent
        got = self._await_replies({setup_key: (name, "setup"), step_key: (name, tick_label(tick))},
                                  max(setup_timeout_s, timeout_s or self.node_timeout_s))
        return got[setup_key], got[step_key]

    def step(self, name: str, tick: int, inputs: Any, timeout_s: float | None = None) -> Any:
        if tick == 0 and timeout_s is None:
            # a node's first step may compile its numba kernels (seconds on a cold cache and a busy machine)
            timeout_s = max(self.node_timeout_s, self.startup_timeout_s)
        return self._request(name, STEP, tick, inputs, what=tick_label(tick), timeout_s=timeout_s)

    def call(self, name: str, op: str, payload: Any, tick: int = -1) -> Any:
        return self._request(name, CALL, tick, payload, op=op, what=op,
                             timeout_s=max(self.node_timeout_s, self.startup_timeout_s))

    def close(self) -> None:
        if self._closed or self.session is None:
            self._closed = True
            return
        self._closed = True
        for name, instance in list(self._instances.items()):
            try:
                self._send(name, Envelope(kind=CLOSE, node=node_key(name), run_id=self.run_id, instance=instance))
            except Exception:
                pass
        try:
            time.sleep(0.02)  # let the close messages leave before the session goes
            self.session.close()
        except Exception:
            pass

    def describe(self) -> dict[str, Any]:
        return {"kind": self.kind, "endpoint": self.endpoint, "pattern": self.pattern,
                "instances": dict(self._instances), "authenticated": True, "auth": self.auth_clock.to_json(),
                "zenoh_usrpwd": self.usrpwd_file is not None}


