"""The node contract: ``setup(config)``, ``step(tick, inputs) -> outputs``, ``call(op, payload)``, ``close()``.

A node is a small class wrapping one part (guidance, sensors, navigation,
control). The same class serves in-process (direct calls) and in its own
process over Zenoh (``cosim node NAME``). Nodes are looked up by name; a
``package.module:Class`` spec names a node class outside the registry (for
plugins and tests).
"""

from __future__ import annotations

import importlib
from abc import ABC, abstractmethod
from typing import Any, Callable

from cosim.errors import CosimError


class Node(ABC):
    """Base class of a node. Subclasses implement ``step`` and override ``setup``; ``call`` for extra operations."""

    name = "node"

    def setup(self, config: Any) -> Any:
        """Build the part from the run's configuration; the return value is sent back to the master."""
        return None

    @abstractmethod
    def step(self, tick: int, inputs: Any) -> Any:
        """Answer tick ``tick``: the part's outputs for ``inputs`` (lock step: one reply per tick)."""
        ...

    def call(self, op: str, payload: Any) -> Any:
        """An extra operation by name (e.g. 'replace_path'); unknown names are errors."""
        raise CosimError(f"node {self.name}: unknown operation {op!r}")

    def close(self) -> None:
        """Release what setup took (files, sessions)."""


class EchoNode(Node):
    """Answers every tick with its input: for measuring a transport and checking a link (`cosim node echo`)."""

    name = "echo"

    def step(self, tick: int, inputs: Any) -> Any:
        return inputs


#: name -> zero-argument factory of the node. The real nodes register in cosim.bus.nodes.
_NODE_FACTORIES: dict[str, Callable[[], Node]] = {}

#: The nodes a closed-loop run needs, in the order they are set up.
RUN_NODES = ("guidance", "sensors", "navigation", "control")


def register_node(name: str, factory: Callable[[], Node]) -> None:
    _NODE_FACTORIES[name] = factory


register_node(EchoNode.name, EchoNode)


def make_node(name: str) -> Node:
    """A fresh node by registered name or ``module:Class`` spec; a clear error when there is none."""
    import cosim.bus.nodes  # noqa: F401  (registers the real nodes)

    if name in _NODE_FACTORIES:
        return _NODE_FACTORIES[name]()
    if ":" in name:
        module_name, _, attr = name.partition(":")
        try:
            factory = getattr(importlib.import_module(module_name), attr)
        except (ImportError, AttributeError) as e:
            raise CosimError(f"node {name!r}: cannot load {attr} from {module_name} ({e})") from None
        node = factory()
        if not isinstance(node, Node):
            raise CosimError(f"node {name!r}: {attr} is not a cosim.bus.node.Node")
        return node
    known = ", ".join(sorted(_NODE_FACTORIES))
    raise CosimError(f"unknown node {name!r}: choose one of {known} (or give module:Class)")
