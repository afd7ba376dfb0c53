"""The Zenoh transport: master side (:class:`ZenohTransport`) and node side (:func:`serve_node`).

Topology: Zenoh peer mode, multicast scouting off, explicit endpoints. The
master listens on ``transport.endpoint`` (loopback by default); each node
connects to it. Key expressions, per node name N:

    cosim/node/N/req   master -> nodes   (pub/sub pattern: ping, setup, step, call, close)
    cosim/node/N/rep   nodes  -> master  (replies, pongs)
    cosim/node/N/q     queryable          (query pattern: the same envelopes via session.get)

Every envelope carries the run id, tick and a sequence number; a node binds
to one run at setup and drops other runs' messages, the master drops replies
of other runs or earlier calls, and both count what they dropped.
"""

from __future__ import annotations

import os
import queue
import socket
import sys
import threading
import time
import uuid
from pathlib import Path
from typing import Any, Callable, Iterable

from cosim.bus import codec
from cosim.bus.messages import (CALL, CLOSE, ERROR, PING, PONG, PROTOCOL_VERSION, REPLY, SETUP, STEP, Envelope,
                                NodeFailure, Pong)
from cosim.bus.node import Node
from cosim.bus.nodes import make_node
from cosim.bus.transport import Transport, tick_label
from cosim.errors import CosimError, NodeError, missing_package

#: liveliness tokens: a master per run, a node per process
ALIVE_MASTER = "cosim/alive/master"
ALIVE_NODE = "cosim/alive/node"

PUBSUB = "pubsub"
QUERY = "query"
#: Chosen by benchmarks/bus_pattern.py: the pattern with the lower p99 round trip.
DEFAULT_PATTERN = PUBSUB

#: How often the master re-sends its discovery ping while waiting for nodes.
PING_PERIOD_S = 0.1
#: Slice of a wait between two supervision checks (child processes alive?).
POLL_SLICE_S = 0.1


class RemoteNodeError(NodeError):
    """A node raised; carries the remote error's exit code when it was a user-facing error."""

    def __init__(self, message: str, exit_code: int = 0) -> None:
        super().__init__(message)
        if exit_code:
            self.exit_code = exit_code


def _zenoh():
    try:
        import zenoh
    except ImportError:
        raise missing_package("eclipse-zenoh", "the Zenoh transport (or run with --transport inprocess)") from None
    return zenoh


def node_key(name: str) -> str:
    """The key-expression segment of a node name (module:Class specs lose their ':')."""
    return name.replace(":", ".").replace("/", ".")


def make_zenoh_config(listen: Iterable[str] = (), connect: Iterable[str] = (), config_file: str | Path | None = None):
    """Peer mode, no multicast scouting, explicit endpoints; a config file adds TLS/auth settings."""
    import json

    zenoh = _zenoh()
    if config_file:
        path = Path(config_file)
        if not path.is_file():
            raise CosimError(f"Zenoh config file {path} not found (transport.zenoh_config / --zenoh-config)")
        try:
            cfg = zenoh.Config.from_file(str(path))
        except Exception as e:
            raise CosimError(f"Zenoh config file {path}: {e}") from None
    else:
        cfg = zenoh.Config()
    cfg.insert_json5("mode", '"peer"')
    cfg.insert_json5("scouting/multicast/enabled", "false")
    cfg.insert_json5("scouting/gossip/enabled", "false")
    cfg.insert_json5("listen/endpoints", json.dumps(list(listen)))
    cfg.insert_json5("connect/endpoints", json.dumps(list(connect)))
    return cfg


def open_session(listen: Iterable[str] = (), connect: Iterable[str] = (), config_file: str | Path | None = None):
    zenoh = _zenoh()
    listen, connect = list(listen), list(connect)
    try:
        return zenoh.open(make_zenoh_config(listen, connect, config_file))
    except CosimError:
        raise  # already says what is wrong (a config file not found or not valid)
    except Exception as e:
        where = f"listen on {', '.join(listen)}" if listen else f"connect to {', '.join(connect)}"
        raise CosimError(f"Zenoh: cannot {where}: {e} (endpoints read like tcp/127.0.0.1:7447; is the port in use? choose another transport.endpoint)") \
            from None


def free_loopback_endpoint() -> str:
    """A tcp endpoint on 127.0.0.1 with a port that is free right now (for tests and child runs)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


def _failure_error(name: str, what: str, f: NodeFailure) -> RemoteNodeError:
    return RemoteNodeError(f"node {name} failed in {what}: {f.error_type}: {f.message}", f.exit_code)


class ZenohTransport(Transport):
    """Master side over Zenoh. ``supervisor()`` is called between wait slices and raises if a child died."""

    kind = "zenoh"

    def __init__(self, endpoint: str, config_file: str | None = None, node_timeout_s: float = 5.0,
                 startup_timeout_s: float = 60.0, pattern: str = DEFAULT_PATTERN,
                 supervisor: Callable[[], None] | None = None, external_nodes: Iterable[str] = (),
                 announce: Callable[[str], None] | None = None) -> None:
        super().__init__()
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
        self._expect: tuple[str, str, int] | None = None  # (node, instance, seq)
        self._seq = 0
        self._sub = None
        self._closed = False
        self._last_decode_error = ""
        self._gone: dict[str, str] = {}

    # -- receiving ----------------------------------------------------------
    def _on_sample(self, sample) -> None:
        try:
            env = codec.decode(sample.payload.to_bytes())
        except codec.CodecError as e:
            self._undecodable(e)
            return
        self._accept(env)

    def _on_liveliness(self, sample) -> None:
        zenoh = _zenoh()
        if sample.kind != zenoh.SampleKind.DELETE:
            return
        parts = str(sample.key_expr).split("/")
        key, instance = parts[-2], parts[-1]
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

    def _undecodable(self, e: Exception) -> None:
        with self._lock:
            self.counters.foreign_dropped += 1
            self._last_decode_error = str(e)

    def _accept(self, env: Any) -> None:
        with self._lock:
            self.counters.messages_received += 1
            if not isinstance(env, Envelope):
                self.counters.foreign_dropped += 1
                return
            if env.kind == PONG:
                if isinstance(env.payload, Pong) and env.run_id == self.run_id:
                    self._pongs.setdefault(env.node, {})[env.payload.instance] = env.payload
                elif env.run_id != self.run_id:
                    self.counters.foreign_dropped += 1
                return
            if env.run_id != self.run_id:
                self.counters.foreign_dropped += 1
                return
            if self._expect is None or (env.node, env.instance, env.seq) != self._expect:
                self.counters.stale_dropped += 1
                return
            self._expect = None
        self._replies.put(env)

    # -- lifecycle ----------------------------------------------------------
    def open(self, run_id: str, names: Iterable[str]) -> None:
        zenoh = _zenoh()
        self.run_id = run_id
        names = list(names)
        self.session = open_session(listen=[self.endpoint], config_file=self.config_file)
        self._sub = self.session.declare_subscriber("cosim/node/*/rep", self._on_sample)
        # liveliness: nodes see this run's master go, the master sees a node's process or link go
        self._token = self.session.liveliness().declare_token(f"{ALIVE_MASTER}/{self.run_id}")
        self._alive_sub = self.session.liveliness().declare_subscriber(f"{ALIVE_NODE}/**", self._on_liveliness)
        for name in names:
            self._pubs[name] = self.session.declare_publisher(
                f"cosim/node/{node_key(name)}/req", congestion_control=zenoh.CongestionControl.BLOCK, express=True)
        self._discover(names)

    def _discover(self, names: list[str]) -> None:
        deadline = time.monotonic() + self.startup_timeout_s
        announced = False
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
                cmds = "; ".join(f"`cosim node {n} --connect {self.endpoint}`" for n in ext)
                self.announce(f"waiting for nodes {', '.join(ext)}: start them with {cmds}")
                announced = True
            if time.monotonic() > deadline:
                busy = [n for n in missing if self._pongs.get(node_key(n))]
                hint = (f"; {', '.join(busy)} answered but are busy with another run" if busy else "")
                raise NodeError(
                    f"node(s) {', '.join(missing)} did not join within {self.startup_timeout_s:g} s on "
                    f"{self.endpoint}{hint}. Start a missing node with `cosim node NAME --connect {self.endpoint}` "
                    "or check the endpoint and firewall")
            self._check_nodes()
            for name in missing:
                self._send(name, Envelope(kind=PING, node=node_key(name), run_id=self.run_id))
            time.sleep(PING_PERIOD_S)

    def _send(self, name: str, env: Envelope) -> None:
        self._pubs[name].put(codec.encode(env))
        with self._lock:
            self.counters.messages_sent += 1

    def _request(self, name: str, kind: str, tick: int, payload: Any, op: str = "", timeout_s: float | None = None,
                 what: str = "") -> Any:
        if self.session is None or self._closed:
            raise NodeError(f"node {name}: the Zenoh transport is not open")
        instance = self._instances[name]
        with self._lock:
            self._seq += 1
            seq = self._seq
            self._expect = (node_key(name), instance, seq)
        env = Envelope(kind=kind, node=node_key(name), run_id=self.run_id, tick=tick, seq=seq, instance=instance,
                       op=op, payload=payload)
        data = codec.encode(env)
        if self.pattern == PUBSUB:
            self._pubs[name].put(data)
        else:
            self.session.get(f"cosim/node/{node_key(name)}/q", self._on_reply, payload=data,
                             timeout=timeout_s or self.node_timeout_s)
        with self._lock:
            self.counters.messages_sent += 1
        timeout_s = timeout_s or self.node_timeout_s
        deadline = time.monotonic() + timeout_s
        while True:
            remaining = deadline - time.monotonic()
            try:
                reply = self._replies.get(timeout=max(0.0, min(POLL_SLICE_S, remaining)))
                break
            except queue.Empty:
                self._check_nodes()
                if time.monotonic() >= deadline:
                    with self._lock:
                        self._expect = None
                    extra = (f"; a message could not be decoded: {self._last_decode_error}"
                             if self._last_decode_error else "")
                    raise NodeError(f"node {name} did not answer {what or kind} within {timeout_s:g} s "
                                    f"(transport.node_timeout_s){extra}")
        if reply.kind == ERROR:
            raise _failure_error(name, what or kind, reply.payload)
        return reply.payload

    def _on_reply(self, reply) -> None:
        if reply.ok is not None:
            self._on_sample(reply.ok)

    def setup(self, name: str, config: Any) -> Any:
        # set-up may load a map, plan or tune: allow it the start-up time, not just a tick's timeout
        return self._request(name, SETUP, -1, config, timeout_s=max(self.node_timeout_s, self.startup_timeout_s),
                             what="setup")

    def step(self, name: str, tick: int, inputs: Any, timeout_s: float | None = None) -> Any:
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
                "instances": dict(self._instances)}


# ----------------------------------------------------------------------------- node side
class NodeServer:
    """Serves one node over Zenoh: binds to one run at a time, answers its calls in order.

    ``once``: exit after the first run closes (child processes of a master).
    ``parent_pid``: exit when that process is gone (a master that crashed).
    """

    def __init__(self, name: str, endpoint: str, config_file: str | Path | None = None, once: bool = False,
                 parent_pid: int | None = None, log: Callable[[str], None] | None = None,
                 idle_unbind_s: float = 60.0, node_factory: Callable[[], Node] | None = None) -> None:
        self.name = name
        self.key = node_key(name)
        self.endpoint = endpoint
        self.config_file = config_file
        self.once = once
        self.parent_pid = parent_pid
        self.log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
        self.idle_unbind_s = idle_unbind_s
        self.node_factory = node_factory or (lambda: make_node(name))
        self.instance = uuid.uuid4().hex[:12]
        self.bound_run = ""
        self.node: Node | None = None
        self._setup_reply: Envelope | None = None
        self._last_reply: Envelope | None = None
        self.foreign_dropped = 0
        self.runs_served = 0
        self._handle_lock = threading.Lock()
        self._handled = 0
        self._handling_s = 0.0
        self._last_message = time.monotonic()
        self._stop = threading.Event()
        self._wake = threading.Event()
        self._master_gone = False
        self._master_watch = None
        self.session = None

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
        zenoh = _zenoh()
        self.session = open_session(connect=[self.endpoint], config_file=self.config_file)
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
            self.log(f"node {self.name}: connecting to {self.endpoint}; waiting for a run")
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
                    if self.bound_run and time.monotonic() - self._last_message > self.idle_unbind_s:
                        self.log(f"node {self.name}: run {self.bound_run} silent for {self.idle_unbind_s:g} s; "
                                 "released")
                        self._unbind()
            return 0
        finally:
            self._unbind()
            try:
                self.session.close()
            except Exception:
                pass

    def _on_message(self, data: bytes, query) -> None:
        with self._handle_lock:
            t0 = time.perf_counter()
            self._last_message = time.monotonic()
            try:
                finished = self._handle(data, query)
            except Exception as e:  # a reply that could not be sent; the master's timeout names this node
                self.log(f"node {self.name}: could not answer: {type(e).__name__}: {e}")
                return
            self._handled += 1
            self._handling_s += time.perf_counter() - t0
            if finished and self.once:
                self._stop.set()

    def _watch_master(self, run_id: str) -> None:
        zenoh = _zenoh()

        def on_change(sample) -> None:
            if sample.kind == zenoh.SampleKind.DELETE:
                self._master_gone = True
                if self.once:
                    self._stop.set()
                else:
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

    def _reply(self, env: Envelope, query) -> None:
        data = codec.encode(env)
        if query is not None:
            query.reply(query.key_expr, data)
            query.drop()
        else:
            self._pub.put(data)

    def _handle(self, data: bytes, query) -> bool:
        """Handle one message; True when a run was closed."""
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
            if self.bound_run:
                mean_us = 1e6 * self._handling_s / max(1, self._handled)
                self.log(f"node {self.name}: run {self.bound_run} closed ({self._handled} messages, "
                         f"{mean_us:.0f} us each to decode, compute, encode and send)")
                self._handled, self._handling_s = 0, 0.0
                self.runs_served += 1
            self._unbind()
            return True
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
            self._reply(reply, query)
        except codec.CodecError as e:
            self._reply(Envelope(kind=ERROR, payload=NodeFailure("CodecError", str(e), 0), **base), query)
        if env.kind == SETUP and reply.kind == REPLY:
            self._setup_reply = reply
        self._last_reply = reply
        return False


def serve_node(name: str, endpoint: str, config_file: str | Path | None = None, once: bool = False,
               parent_pid: int | None = None) -> int:
    """Serve a node until interrupted (``cosim node NAME --connect ENDPOINT``)."""
    server = NodeServer(name, endpoint, config_file=config_file, once=once, parent_pid=parent_pid)
    try:
        return server.serve()
    except KeyboardInterrupt:
        return 130
