"""Transports carry the master's calls to the nodes; the in-process one calls them directly.

The master talks to every transport the same way: ``open`` (find the nodes),
``setup``, ``step`` (one tick), ``call`` (extra operations), ``close``. Calls
are sequential and lock-step: ``step(name, tick, ...)`` returns only once that
node has answered that tick. Only the set-up goes wider: ``setup_many`` and
``setup_and_step`` (guidance's set-up and first plan) let a transport to other
processes send before it waits, so the nodes set up side by side.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, Callable, Iterable

from cosim.bus import codec
from cosim.bus.node import Node
from cosim.bus.nodes import make_node
from cosim.errors import CosimError, NodeError


@dataclass
class BusCounters:
    """Messages a transport received and dropped (they never reach the loop)."""

    foreign_dropped: int = 0   # another run's messages
    stale_dropped: int = 0     # this run's, but an earlier call's (late or duplicate replies)
    messages_sent: int = 0
    messages_received: int = 0
    unauthenticated_dropped: int = 0  # not sealed with this run's secret (a stranger, another run, corrupt)
    replayed_dropped: int = 0         # sealed, but a copy of a message already received
    #: the transport seals its messages (Zenoh); the two counters above are reported only then
    authenticated: bool = False

    def to_json(self) -> dict[str, int]:
        out = {"foreign_dropped": self.foreign_dropped, "stale_dropped": self.stale_dropped,
               "messages_sent": self.messages_sent, "messages_received": self.messages_received}
        if self.authenticated:
            out.update(unauthenticated_dropped=self.unauthenticated_dropped, replayed_dropped=self.replayed_dropped)
        return out


class Transport(ABC):
    """Master side of a transport (abstract: InProcessTransport, ZenohTransport)."""

    kind = "abstract"

    def __init__(self) -> None:
        self.counters = BusCounters()
        self.run_id = ""

    @abstractmethod
    def open(self, run_id: str, names: Iterable[str], first: Iterable[str] | None = None) -> None:
        """Start a run ``run_id`` with the nodes ``names`` (a missing one is a NodeError).

        ``first``: the nodes to wait for now (default: all of them); each of the others is waited for when it
        is first addressed, so the master can put the first node to work while the others still start.
        """
        ...

    @abstractmethod
    def setup(self, name: str, config: Any) -> Any:
        """Send node ``name`` its configuration; returns what its ``setup`` returned."""
        ...

    def setup_many(self, configs: dict[str, Any],
                   while_nodes_work: Callable[[], None] | None = None) -> dict[str, Any]:
        """Set up several nodes ({name: config}) and run ``while_nodes_work`` (the master's own set-up work);
        the nodes' answers by name. A transport to other processes sends them all, runs ``while_nodes_work``,
        then waits, so the nodes set up side by side and alongside the master; here, one after the other
        in that order, then ``while_nodes_work``."""
        got = {name: self.setup(name, config) for name, config in configs.items()}
        if while_nodes_work is not None:
            while_nodes_work()
        return got

    def setup_and_step(self, name: str, config: Any, tick: int, inputs: Any, timeout_s: float | None = None,
                       while_node_works: Callable[[], None] | None = None) -> tuple[Any, Any]:
        """Set up node ``name``, then one call of it (a plan before tick 0); both answers. A transport to other
        processes sends both, calls ``while_node_works`` (the master's own slow work, overlapping the node's),
        then waits; here, set-up then step, and ``while_node_works`` is not called."""
        return self.setup(name, config), self.step(name, tick, inputs, timeout_s=timeout_s)

    @abstractmethod
    def step(self, name: str, tick: int, inputs: Any, timeout_s: float | None = None) -> Any:
        """One lock-step call; ``timeout_s`` overrides the node timeout (e.g. for planning)."""
        ...

    @abstractmethod
    def call(self, name: str, op: str, payload: Any, tick: int = -1) -> Any:
        """An extra operation ``op`` of node ``name`` (e.g. 'replace_path'); returns its answer."""
        ...

    def close(self) -> None:
        """Tell the nodes the run is over and release the transport (idempotent, never raises)."""

    def check_alive(self) -> None:
        """Raise NodeError naming a node of this run that died or left (the master calls it every tick)."""

    def describe(self) -> dict[str, Any]:
        return {"kind": self.kind}


def tick_label(tick: int) -> str:
    """How an error names a tick: ticks before 0 are the set-up calls (planning)."""
    return f"tick {tick}" if tick >= 0 else "planning, before tick 0"


def _wrap_failure(name: str, what: str, e: BaseException) -> CosimError:
    if isinstance(e, CosimError):
        return e
    return NodeError(f"node {name} failed in {what}: {type(e).__name__}: {e}")


class InProcessTransport(Transport):
    """Direct calls on node objects in this process: the fastest transport.

    ``through_codec`` sends every input and output through the wire format
    (as Zenoh would), to check that serialisation changes nothing.
    """

    kind = "inprocess"

    def __init__(self, nodes: dict[str, Node] | None = None, through_codec: bool = False) -> None:
        super().__init__()
        self._given = dict(nodes or {})
        self.nodes: dict[str, Node] = {}
        self.through_codec = through_codec

    def _io(self, value: Any) -> Any:
        return codec.roundtrip(value) if self.through_codec else value

    def open(self, run_id: str, names: Iterable[str], first: Iterable[str] | None = None) -> None:
        self.run_id = run_id
        for name in names:
            self.nodes[name] = self._given.get(name) or make_node(name)

    def _node(self, name: str) -> Node:
        try:
            return self.nodes[name]
        except KeyError:
            raise NodeError(f"node {name} is not part of this run") from None

    def setup(self, name: str, config: Any) -> Any:
        try:
            return self._io(self._node(name).setup(self._io(config)))
        except Exception as e:
            raise _wrap_failure(name, "setup", e) from e

    def step(self, name: str, tick: int, inputs: Any, timeout_s: float | None = None) -> Any:
        try:
            return self._io(self._node(name).step(tick, self._io(inputs)))
        except Exception as e:
            raise _wrap_failure(name, tick_label(tick), e) from e

    def call(self, name: str, op: str, payload: Any, tick: int = -1) -> Any:
        try:
            return self._io(self._node(name).call(op, self._io(payload)))
        except Exception as e:
            raise _wrap_failure(name, op, e) from e

    def close(self) -> None:
        for node in self.nodes.values():
            try:
                node.close()
            except Exception:  # closing must not hide the run's own outcome
                pass
        self.nodes.clear()
