"""Bus: nodes, typed messages, transports (in-process, Zenoh) and the lock-step protocol.

    from cosim.bus.node import Node, RUN_NODES                   # the node contract
    from cosim.bus.nodes import make_node, BUILTIN_NODES         # the built-in nodes by name (or module:Class)
    from cosim.bus.transport import InProcessTransport            # direct calls (fastest)
    from cosim.bus.zenoh_bus import ZenohTransport, serve_node    # master side / node side over Zenoh
    from cosim.bus.processes import NodeProcesses                 # child node processes and their supervision
    from cosim.bus.launch import make_transport                   # a run's transport and its node processes
    from cosim.bus import codec                                   # lossless msgpack wire format

A transport is used the same way whatever carries it: ``open(run_id, names)``,
``setup(name, config)``, ``step(name, tick, inputs)``, ``call(name, op, payload)``,
``close()``. Every call is lock-step: it returns once that node answered it.
"""
