"""Building the transport a run asks for: in-process, or Zenoh with the node processes it starts.

The master calls :func:`make_transport` once per run; the Zenoh package itself
is imported only when a Zenoh transport opens (cosim.bus.zenoh_bus).
"""

from __future__ import annotations

import socket
import sys
from pathlib import Path

from cosim.bus.node import RUN_NODES
from cosim.bus.processes import NodeProcesses
from cosim.bus.transport import InProcessTransport, Transport
from cosim.bus.zenoh_bus import DEFAULT_PATTERN, ZenohTransport, free_loopback_endpoint
from cosim.errors import CosimError
from cosim.scenario import Scenario, ScenarioError


def make_transport(sc: Scenario, scenario_dir: Path | None, out_dir: Path, endpoint: str | None = None,
                   pattern: str | None = None) -> tuple[Transport, NodeProcesses | None]:
    """The transport ``sc.transport`` asks for, and its child node processes (None in process or none started).

    A relative ``transport.zenoh_config`` starts at ``scenario_dir`` (the scenario file's folder; None: the
    working directory). ``endpoint`` and ``pattern`` override the scenario's (--endpoint, benchmarks); the
    children's logs go to ``out_dir/nodes``.
    """
    tc = sc.transport
    if tc.kind == "inprocess":
        return InProcessTransport(), None
    if tc.kind != "zenoh":
        raise CosimError(f"unknown transport {tc.kind!r}: use zenoh or inprocess")
    chosen_endpoint = endpoint or tc.endpoint
    cfg_file = tc.zenoh_config
    if cfg_file and not Path(cfg_file).is_absolute() and scenario_dir is not None:
        cfg_file = str(Path(scenario_dir) / cfg_file)
    unknown = sorted(set(tc.external_nodes) - set(RUN_NODES))
    if unknown:
        raise ScenarioError(f"transport.external_nodes: unknown node(s) {unknown}; the nodes are "
                            f"{', '.join(RUN_NODES)}")
    children = [n for n in RUN_NODES if n not in tc.external_nodes]
    if not tc.external_nodes and endpoint is None:
        chosen_endpoint = usable_loopback_endpoint(chosen_endpoint)
    procs = NodeProcesses(children, chosen_endpoint, cfg_file, log_dir=out_dir / "nodes")
    transport = ZenohTransport(chosen_endpoint, cfg_file, node_timeout_s=tc.node_timeout_s,
                               startup_timeout_s=tc.startup_timeout_s,
                               pattern=pattern or DEFAULT_PATTERN, supervisor=procs.check,
                               external_nodes=tc.external_nodes)
    return transport, procs


def usable_loopback_endpoint(endpoint: str) -> str:
    """The endpoint, or a free loopback port when it is a busy loopback port (another run holds it).

    Only for runs whose nodes are all our own children: nobody else needs to know the port.
    """
    proto, _, addr = endpoint.partition("/")
    host, _, port = addr.rpartition(":")
    if proto != "tcp" or host not in ("127.0.0.1", "localhost") or not port.isdigit():
        return endpoint
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # a port left in TIME_WAIT is free to Zenoh too
        try:
            s.bind(("127.0.0.1", int(port)))
            return endpoint
        except OSError:
            free = free_loopback_endpoint()
            print(f"note: {endpoint} is in use (another run?); this run's nodes use {free}", file=sys.stderr)
            return free
