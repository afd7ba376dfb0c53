"""Bus: nodes, typed messages, transports (in-process, Zenoh) and the lock-step protocol."""
