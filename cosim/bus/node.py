"""The node contract: ``setup(config)``, ``step(tick, inputs) -> outputs``, ``call(op, payload)``, ``close()``.

A node is a small class wrapping one part (guidance, sensors, navigation,
control). The same class serves in-process (direct calls) and in its own
process over Zenoh (``cosim node NAME``). The built-in nodes and the lookup by
name live in :mod:`cosim.bus.nodes`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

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


#: The nodes a closed-loop run needs, in the order they are set up.
RUN_NODES = ("guidance", "sensors", "navigation", "control")
