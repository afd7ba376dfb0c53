"""Bus: nodes, typed messages, transports (in-process, Zenoh) and the lock-step protocol.

    from cosim.bus.node import Node, RUN_NODES                   # the node contract
    from cosim.bus.nodes import make_node, BUILTIN_NODES         # the built-in nodes by name (or module:Class)
    from cosim.bus.transport import InProcessTransport            # direct calls (fastest)
    from cosim.bus.zenoh_bus import ZenohTransport                # master side over Zenoh
    from cosim.bus.zenoh_node import NodeServer, serve_node       # node side over Zenoh
    from cosim.bus.auth import Sealer, Opener, SecretSource       # the run's secret: sealing, replays, sources
    from cosim.bus.processes import NodeProcesses                 # child node processes and their supervision
    # cosim.bus.node_launcher: the process that loads what the child nodes share once and forks each
    from cosim.bus.launch import make_transport                   # a run's transport and its node processes
    from cosim.bus import codec                                   # lossless msgpack wire format

A transport is used the same way whatever carries it: ``open(run_id, names, first=None)``,
``setup(name, config)``, ``step(name, tick, inputs)``, ``call(name, op, payload)``,
``close()``. Every call is lock-step: it returns once that node answered it.
"""
