"""Lock-step pattern choice: explicit request/reply over pub/sub vs Zenoh queryables (session.get).

    .venv/bin/python benchmarks/bus_pattern.py [--calls N]

One echo node in its own process (``cosim node echo``), the master transport in
this one; each call is one lock-step round trip carrying a payload the size of
a tick's messages (small: a command; large: sensor readings, ~10 kB). Prints
mean, median and p99 per pattern and payload, the p99 ratio query/pubsub, and
which pattern has the lower p99 (the one cosim.bus.zenoh_bus.DEFAULT_PATTERN
must name).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

import numpy as np

from cosim import paths
from cosim.bus.auth import new_secret
from cosim.bus.zenoh_bus import DEFAULT_PATTERN, PUBSUB, QUERY, ZenohTransport, free_loopback_endpoint

PAYLOADS = {
    "small": {"v_cmd": 1.0, "steer_rate_cmd": 0.1, "reason": "cruise"},
    "large": {"lidar": np.zeros((370, 2)), "distances": np.zeros(370), "flags": list(range(20))},
}


def measure(pattern: str, calls: int) -> dict[str, np.ndarray]:
    ep = free_loopback_endpoint()
    secret = new_secret()
    env = dict(os.environ, COSIM_NODE_ONCE="1", COSIM_NODE_PARENT_PID=str(os.getpid()), COSIM_BUS_SECRET=secret.hex())
    proc = subprocess.Popen([sys.executable, "-m", "cosim.cli", "node", "echo", "--connect", ep], env=env,
                            cwd=paths.PROJECT_ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    tr = ZenohTransport(ep, pattern=pattern, startup_timeout_s=30.0, secret=secret)
    out = {}
    try:
        tr.open(f"bench-{pattern}", ["echo"])
        tr.setup("echo", None)
        for name, payload in PAYLOADS.items():
            for k in range(200):  # warm-up
                tr.step("echo", k, payload)
            lat = np.empty(calls)
            for k in range(calls):
                t0 = time.perf_counter()
                tr.step("echo", k, payload)
                lat[k] = time.perf_counter() - t0
            out[name] = lat * 1e6
    finally:
        tr.close()
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            proc.kill()
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--calls", type=int, default=3000)
    args = ap.parse_args()
    res = {p: measure(p, args.calls) for p in (PUBSUB, QUERY)}
    print(f"lock-step round trip, {args.calls} calls per cell (us)")
    print(f"{'pattern':8} {'payload':8} {'mean':>8} {'p50':>8} {'p99':>8} {'max':>8}")
    for p, by in res.items():
        for name, lat in by.items():
            print(f"{p:8} {name:8} {lat.mean():8.0f} {np.median(lat):8.0f} {np.percentile(lat, 99):8.0f} "
                  f"{lat.max():8.0f}")
    p99 = {p: max(np.percentile(lat, 99) for lat in by.values()) for p, by in res.items()}
    best = min(p99, key=p99.get)
    print(f"p99 ratio query/pubsub: {p99[QUERY] / p99[PUBSUB]:.2f}; lower p99: {best}; "
          f"DEFAULT_PATTERN = {DEFAULT_PATTERN}{'' if best == DEFAULT_PATTERN else '  <-- differs on this machine'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
