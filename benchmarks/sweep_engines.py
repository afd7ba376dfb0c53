"""Ray against Dask as the sweep's engine, on this machine: time to start, overhead per task, memory.

    .venv/bin/python benchmarks/sweep_engines.py [--tasks N] [--engine dask|ray|both]

Each engine runs in a fresh process: a local cluster of 2 worker processes
(1 thread each, as a sweep uses it) is started on loopback, then
- start: from the call that starts the cluster to the first task's result
  (Ray starts its worker processes lazily, so the first task is part of it);
- overhead per task: N empty tasks submitted at once, wall time / N; and one
  task at a time (submit, wait), the mean round trip;
- memory: resident set of the whole cluster (this process and every child
  process: scheduler, nanny, workers, Ray's GCS/raylet/dashboard...).
An engine that is not installed is reported and skipped. The sweep uses Dask
(cosim/sweep/engine.py); this script stays to measure the choice again.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time


def _noop(i: int) -> int:
    return i


def _cluster_rss_mb() -> float:
    import psutil

    me = psutil.Process()
    total = me.memory_info().rss
    for child in me.children(recursive=True):
        try:
            total += child.memory_info().rss
        except psutil.Error:
            pass
    return total / 1e6


def measure_dask(n_tasks: int) -> dict:
    from dask.distributed import Client, LocalCluster

    t0 = time.perf_counter()
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address=None)
    client = Client(cluster)
    client.submit(_noop, -1, pure=False).result()
    start_s = time.perf_counter() - t0
    t1 = time.perf_counter()
    futs = client.map(_noop, range(n_tasks), pure=False)
    client.gather(futs)
    batch_ms = (time.perf_counter() - t1) / n_tasks * 1e3
    t2 = time.perf_counter()
    for i in range(50):
        client.submit(_noop, i, pure=False).result()
    roundtrip_ms = (time.perf_counter() - t2) / 50 * 1e3
    rss = _cluster_rss_mb()
    client.close()
    cluster.close()
    return {"start_s": start_s, "per_task_batch_ms": batch_ms, "per_task_roundtrip_ms": roundtrip_ms,
            "memory_mb": rss}


def measure_ray(n_tasks: int) -> dict:
    import ray

    t0 = time.perf_counter()
    ray.init(num_cpus=2, include_dashboard=False, _node_ip_address="127.0.0.1", log_to_driver=False)
    noop = ray.remote(num_cpus=1)(_noop)
    ray.get(noop.remote(-1))
    ray.get([noop.remote(-2), noop.remote(-3)])  # both workers up
    start_s = time.perf_counter() - t0
    t1 = time.perf_counter()
    ray.get([noop.remote(i) for i in range(n_tasks)])
    batch_ms = (time.perf_counter() - t1) / n_tasks * 1e3
    t2 = time.perf_counter()
    for i in range(50):
        ray.get(noop.remote(i))
    roundtrip_ms = (time.perf_counter() - t2) / 50 * 1e3
    rss = _cluster_rss_mb()
    ray.shutdown()
    return {"start_s": start_s, "per_task_batch_ms": batch_ms, "per_task_roundtrip_ms": roundtrip_ms,
            "memory_mb": rss}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", type=int, default=500)
    ap.add_argument("--engine", choices=("dask", "ray", "both"), default="both")
    ap.add_argument("--child", choices=("dask", "ray"), help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        fn = measure_dask if a.child == "dask" else measure_ray
        print(json.dumps(fn(a.tasks)))
        return 0
    engines = ("dask", "ray") if a.engine == "both" else (a.engine,)
    print(f"local cluster, 2 worker processes, {a.tasks} empty tasks")
    print(f"{'engine':8s} {'start s':>8s} {'per task (batch) ms':>20s} {'round trip ms':>14s} {'memory MB':>10s}")
    for eng in engines:
        p = subprocess.run([sys.executable, __file__, "--child", eng, "--tasks", str(a.tasks)],
                           capture_output=True, text=True)
        lines = [ln for ln in p.stdout.splitlines() if ln.startswith("{")]
        if p.returncode or not lines:
            tail = (p.stderr.strip().splitlines() or ["?"])[-1]
            print(f"{eng:8s} not measured: {tail}")
            continue
        r = json.loads(lines[-1])
        print(f"{eng:8s} {r['start_s']:8.2f} {r['per_task_batch_ms']:20.2f} {r['per_task_roundtrip_ms']:14.2f} "
              f"{r['memory_mb']:10.0f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
