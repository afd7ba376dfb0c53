"""Building the transport a run asks for: in-process, or Zenoh with the node processes it starts.

The master calls :func:`make_transport` once per run; the Zenoh package itself
is imported only when a Zenoh transport opens (cosim.bus.zenoh_bus).

Each Zenoh run gets a fresh bus secret, written to ``bus.secret`` (mode 0600)
in the run folder for hand-started nodes and handed to the child nodes in
their environment; a run whose nodes are all children also requires Zenoh's
user/password login, derived from the secret (``zenoh_users``, 0600, holds the
master's dictionary). :func:`remove_run_secrets` deletes both at the end.
"""

from __future__ import annotations

from pathlib import Path

from cosim.bus.auth import SECRET_FILE_NAME, new_secret, write_secret_file
from cosim.bus.node import RUN_NODES
from cosim.bus.processes import NodeProcesses
from cosim.bus.transport import InProcessTransport, Transport
from cosim.bus.zenoh_bus import DEFAULT_PATTERN, ZenohTransport
from cosim.bus.zenoh_session import is_own_loopback
from cosim.errors import CosimError
from cosim.scenario import Scenario, ScenarioError


#: the master's Zenoh user/password dictionary in the run folder (runs whose nodes are all its children)
USRPWD_FILE_NAME = "zenoh_users"


def make_transport(sc: Scenario, scenario_dir: Path | None, out_dir: Path, endpoint: str | None = None,
                   pattern: str | None = None) -> tuple[Transport, NodeProcesses | None]:
    """The transport ``sc.transport`` asks for, and its child node processes (None in process or none started).

    A relative ``transport.zenoh_config`` starts at ``scenario_dir`` (the scenario file's folder; None: the
    working directory). ``endpoint`` and ``pattern`` override the scenario's (--endpoint, benchmarks); the
    children's logs go to ``out_dir/nodes``. The children start when the transport listens (its ``open``).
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
    # a port nobody else needs to know is ours to choose again when another run took it first
    own_port = not tc.external_nodes and endpoint is None and is_own_loopback(chosen_endpoint)
    usrpwd = not tc.external_nodes  # every node knows the secret at its start: it can log in to Zenoh with it
    secret = new_secret()
    out_dir.mkdir(parents=True, exist_ok=True)
    secret_file = write_secret_file(out_dir, secret).resolve()
    procs = NodeProcesses(children, chosen_endpoint, cfg_file, log_dir=out_dir / "nodes", secret=secret,
                          zenoh_usrpwd=usrpwd)
    transport = ZenohTransport(chosen_endpoint, cfg_file, node_timeout_s=tc.node_timeout_s,
                               startup_timeout_s=tc.startup_timeout_s,
                               pattern=pattern or DEFAULT_PATTERN, supervisor=procs.check,
                               external_nodes=tc.external_nodes, secret=secret, secret_file=secret_file,
                               choose_port=own_port, on_listening=procs.start,
                               usrpwd_file=out_dir / USRPWD_FILE_NAME if usrpwd else None)
    procs.prepare()  # the launcher loads what the nodes share while the master loads its world and listens
    return transport, procs


def remove_run_secrets(out_dir: Path) -> None:
    """Delete a finished run's secret files (its secret is worthless after the run; no need to keep it)."""
    for name in (SECRET_FILE_NAME, USRPWD_FILE_NAME):
        try:
            (Path(out_dir) / name).unlink()
        except FileNotFoundError:
            pass
