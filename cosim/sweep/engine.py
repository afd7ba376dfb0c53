"""The sweep's engine: Dask distributed. A local cluster on loopback, or an existing cluster by address.

Dask over Ray, measured on this project's 2-core machine with
benchmarks/sweep_engines.py (2 worker processes): Dask starts in 0.7 s
against Ray's 3.0 s and the whole cluster holds 234 MB against 1178 MB; per
task both are far under a run's cost (Dask 1.9 ms batched, Ray 0.7 ms).

- No address (and no DASK_SCHEDULER_ADDRESS, Dask's own variable): a local
  cluster of worker processes, one thread each, as many as the cores at most,
  listening on 127.0.0.1 only, without dashboards.
- An address (tcp://HOST:8786, tls://...): that cluster's scheduler; Dask's
  own configuration supplies TLS (distributed.comm.tls.*, README).
A worker that dies while it holds a run: the scheduler gives the run to
another worker (Dask's allowed-failures); once that is spent the run's future
fails with KilledWorker, which the sweep records as the run's error.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from typing import Any, Callable, Iterator

from cosim.errors import CosimError, missing_package


@dataclass
class EngineInfo:
    scheduler: str
    local: bool
    workers: int


def _dask():
    try:
        import dask
        import distributed
    except ImportError:
        raise missing_package("dask[distributed]", "cosim sweep") from None
    return dask, distributed


def local_worker_count(requested: int | None, n_runs: int) -> int:
    """Worker processes of a local cluster: the request (default one per core), never more than the cores
    or the runs to make."""
    cores = os.cpu_count() or 1
    want = cores if requested is None else int(requested)
    return max(1, min(want, cores, max(1, n_runs)))


class Engine:
    """A Dask client (and the local cluster it started, if it did). Use as a context manager."""

    def __init__(self, address: str | None = None, workers: int | None = None, n_runs: int = 1,
                 preload: tuple[str, ...] = ()) -> None:
        """preload: modules a local cluster's workers import as they start (an existing cluster's
        workers are started by their owner: `dask worker --preload MODULE`)."""
        dask, distributed = _dask()
        self.cluster = None
        address = address or dask.config.get("scheduler-address", None)
        if address:
            try:
                self.client = distributed.Client(address, timeout="20s")
            except (OSError, TimeoutError) as e:
                raise CosimError(f"--address {address}: cannot reach a Dask scheduler there ({e}); start one "
                                 "with `dask scheduler` (README: sweeps on a cluster) or leave --address out "
                                 "for a local cluster") from None
            self.local = False
        else:
            n = local_worker_count(workers, n_runs)
            self.cluster = distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                                    host="127.0.0.1", dashboard_address=None,
                                                    worker_dashboard_address=None, silence_logs=40,
                                                    preload=list(preload))
            self.client = distributed.Client(self.cluster)
            self.local = True

    def info(self) -> EngineInfo:
        workers = self.client.scheduler_info().get("workers", {})
        return EngineInfo(scheduler=self.client.scheduler.address, local=self.local, workers=len(workers))

    def run_all(self, fn: Callable[..., dict], jobs: list[tuple[str, tuple]]) -> Iterator[tuple[str, dict | None,
                                                                                                   str | None]]:
        """Submit fn(*args) for each (key, args) now; the iterator yields (key, result, None) or
        (key, None, error) as each ends."""
        futures = {self.client.submit(fn, *args, key=key, pure=False): key for key, args in jobs}
        return self._as_completed(futures)

    def _as_completed(self, futures: dict) -> Iterator[tuple[str, dict | None, str | None]]:
        _, distributed = _dask()
        for fut in distributed.as_completed(list(futures)):
            key = futures[fut]
            try:
                yield key, fut.result(), None
            except Exception as e:  # noqa: BLE001 - e.g. KilledWorker: recorded as the run's error
                yield key, None, f"{type(e).__name__}: {e}"
            finally:
                fut.release()

    def versions(self) -> dict[str, Any]:
        dask, distributed = _dask()
        return {"dask": dask.__version__, "distributed": distributed.__version__}

    def close(self) -> None:
        for fn in (self.client.close, self.cluster.close if self.cluster is not None else None):
            if fn is None:
                continue
            try:
                fn()
            except Exception as e:  # noqa: BLE001 - closing must not hide the sweep's result
                print(f"warning: closing the engine: {e}", file=sys.stderr)

    def __enter__(self) -> "Engine":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
