"""Small nodes for the bus tests (importable by child processes as tests.bus_helpers:NAME)."""

from __future__ import annotations

import os
import time

import numpy as np

from cosim.bus.node import Node


class CounterNode(Node):
    """Adds its input to a running total; the total travels back with an array (to check dtypes)."""

    name = "counter"

    def setup(self, config):
        self.total = float(config.get("start", 0.0)) if isinstance(config, dict) else 0.0
        self.rng = np.random.default_rng(config.get("seed", 0) if isinstance(config, dict) else 0)
        return {"pid": os.getpid()}

    def step(self, tick, inputs):
        self.total += float(inputs) + self.rng.normal()
        return {"tick": tick, "total": self.total, "vec": np.array([self.total, 1.0 / 3.0, np.pi])}

    def call(self, op, payload):
        if op == "sleep":
            time.sleep(float(payload))
            return "slept"
        if op == "crash":
            os._exit(7)
        if op == "fail":
            raise ValueError("asked to fail")
        return super().call(op, payload)


class EchoNode(Node):
    name = "echo"

    def step(self, tick, inputs):
        return inputs


class SetupClockNode(Node):
    """Says when its set-up began and ended (monotonic clock: the tests serve it from a thread of their own
    process); the set-up sleeps ``sleep_s`` and fails when asked to."""

    name = "setup_clock"
    #: (node name, monotonic time) of every set-up as it begins
    began_at: list = []

    def setup(self, config):
        began = time.monotonic()
        SetupClockNode.began_at.append((self.name, began))
        time.sleep(float(config.get("sleep_s", 0.0)))
        if config.get("fail"):
            raise ValueError("asked to fail its set-up")
        self.config = config
        return {"began": began, "ended": time.monotonic()}

    def step(self, tick, inputs):
        return {"tick": tick, "inputs": inputs, "config": self.config}


class OtherSetupClockNode(SetupClockNode):
    """The same, under another name (a second node of one run)."""

    name = "other_setup_clock"
