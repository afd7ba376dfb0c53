"""stp tuning (seed C6): drive the whole path once per candidate look-ahead, keep the least error.

Each candidate runs the compiled whole-path loop (:func:`cosim.control._core.simulate_path`:
the avatar controller on the kinematic car, no events, the estimate = true pose
plus seeded white noise of the seed's EKF output size) — about a millisecond per
candidate on a campus route — and the candidates are spread over worker
processes. The criterion is the seed's: the smallest *maximum* cross-track
error among the runs that reach the goal (the seed aborts at 1, 2, 4 m and
retries; here every candidate sees the same noise sequence, so one pass with a
4 m abort replaces the three). Each candidate runs three noise realisations and
is judged by the mean of their maxima, so the choice does not hang on one
noise draw. Ties go to the smaller RMS error.

The cache belongs to the caller: key it with :func:`tuning_key` (the path's
:func:`path_hash` plus the scenario sections that change the result).
"""

from __future__ import annotations

import atexit
import hashlib
import math
import multiprocessing
import os
import time
import warnings
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass

import numpy as np

from cosim.control import _core
from cosim.control.controller import STP_MAX, STP_MIN, ControlError, control_params, path_arrays
from cosim.scenario import Scenario
from cosim.world.state import ReferencePath

#: a run is abandoned once its cross-track error exceeds this (the seed's largest threshold)
ABORT_ERROR_M = 4.0
#: noise of the estimate in the trial runs: the seed's EKF output noise (K: 0.05 m, 0.005 rad)
ESTIMATE_SIGMA_M = 0.05
ESTIMATE_SIGMA_RAD = 0.005
#: noise realisations per candidate (the criterion averages their maximum errors)
NOISE_RUNS = 3
#: below this estimated search time, workers=None stays in this process
POOL_MIN_SECONDS = 1.0


@dataclass(frozen=True)
class StpTrial:
    """One candidate's whole-path runs (figures averaged over the noise realisations)."""

    stp: float
    max_error_m: float         # mean over the noise runs of each run's maximum |cross-track error|
    rms_error_m: float
    rms_heading_error_rad: float
    time_to_goal_s: float      # inf when the run did not reach the goal
    reached_goal: bool


@dataclass(frozen=True)
class StpTuning:
    """The chosen stp, its maximum tracking error, the wall time tuning took, and every trial."""

    stp: float
    tracking_error_m: float
    seconds: float
    table: tuple[StpTrial, ...]
    workers: int = 1


def seed_candidates() -> np.ndarray:
    """The seed's grid: 0.001, 0.002, ... 0.1."""
    return np.round(np.arange(1, 101) * STP_MIN, 6)


def path_hash(path: ReferencePath) -> str:
    """A stable hash of a path's geometry (samples and headings), for the caller's stp cache."""
    h = hashlib.sha256()
    for a in (path.xy, path.heading, path.s_m):
        h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    return h.hexdigest()


def tuning_key(path: ReferencePath, scenario: Scenario) -> str:
    """Cache key of a tuning: the path's hash plus everything of the scenario the result depends on."""
    h = hashlib.sha256(path_hash(path).encode())
    for part in (scenario.vehicle, scenario.controller, scenario.simulation.dt_s, scenario.simulation.seed,
                 scenario.events.dry_mu):
        h.update(repr(part).encode())
    return h.hexdigest()


def max_ticks_for(path: ReferencePath, dt_s: float) -> int:
    """Generous tick budget: the whole path at 0.5 m/s plus a minute."""
    return int(math.ceil((path.length_m / 0.5 + 60.0) / dt_s))


def _run_chunk(args) -> list[tuple[float, float, float, float, float, bool]]:
    """Run candidates; per candidate: (stp, mean max error, rms error, rms heading error, mean ticks, all reached)."""
    kind, xy, heading, s_m, base_params, spacing, stps, mu, max_ticks, abort, pos_sigma, head_sigma, seeds = args
    out = []
    for stp in stps:
        p = base_params.copy()
        p[_core.P_AHEAD_M] = math.ceil(1.0 / stp - 1e-9) * spacing
        maxima, sq, sq_h, ticks, reached = [], 0.0, 0.0, 0.0, True
        # the same noise sequences for every candidate: differences come from stp alone
        for seed in seeds:
            mx, rms, rms_h, n, ok = _core.simulate_path(kind, xy, heading, s_m, p, mu, max_ticks, abort,
                                                        pos_sigma, head_sigma, seed)
            maxima.append(mx)
            sq += rms * rms
            sq_h += rms_h * rms_h
            ticks += n
            reached = reached and ok
        k = len(seeds)
        out.append((float(stp), float(np.mean(maxima)), math.sqrt(sq / k), math.sqrt(sq_h / k), ticks / k, reached))
    return out


_POOLS: dict[int, ProcessPoolExecutor] = {}
#: processes tune_stp uses when its caller does not say (None: decided by a probe, up to every core).
#: A sweep worker sets 1 (cosim.sweep.worker): the engine already gives each core a run, so tuning
#: stays in the worker's own process and no worker starts processes of its own.
DEFAULT_WORKERS: int | None = None


def _pool(n_workers: int) -> ProcessPoolExecutor:
    """A pool kept for the process's life (starting workers costs about a second; tuning may run often)."""
    pool = _POOLS.get(n_workers)
    if pool is None:
        # forkserver: workers fork from a clean server that has imported this module once, not from a
        # parent that may run SUMO or Zenoh threads
        if "forkserver" in multiprocessing.get_all_start_methods():
            ctx = multiprocessing.get_context("forkserver")
            ctx.set_forkserver_preload([__name__])
        else:
            ctx = multiprocessing.get_context("spawn")
        pool = _POOLS[n_workers] = ProcessPoolExecutor(max_workers=n_workers, mp_context=ctx)
    return pool


@atexit.register
def _close_pools() -> None:
    for pool in _POOLS.values():
        pool.shutdown(wait=False, cancel_futures=True)
    _POOLS.clear()


def tune_stp(path: ReferencePath, scenario: Scenario, *, workers: int | None = None,
             candidates=None, mu: float | None = None, position_sigma_m: float = ESTIMATE_SIGMA_M,
             heading_sigma_rad: float = ESTIMATE_SIGMA_RAD, noise_runs: int = NOISE_RUNS) -> StpTuning:
    """Simulate the whole path for each candidate stp and keep the one with the least tracking error.

    workers: processes (1 = in this process; None = DEFAULT_WORKERS, or when that is None every core,
    unless a probe candidate shows the whole search takes under POOL_MIN_SECONDS here, where starting
    workers would cost more).
    Workers start by forkserver (safe beside SUMO and Zenoh threads), so a script calling this
    needs the usual ``if __name__ == "__main__":`` guard; without it tuning falls back to one core.
    candidates: stp values (default the seed's 0.001..0.1 step 0.001).
    mu: road friction of the trial runs (default the scenario's dry value).
    position_sigma_m, heading_sigma_rad: noise of the estimate the controller sees; each candidate
    runs noise_runs times, seeded scenario.simulation.seed + i, and is judged by the mean of the
    runs' maximum errors (0 noise: one run, and the shortest look-ahead always wins).
    """
    t0 = time.perf_counter()
    xy, heading, s_m = path_arrays(path)
    stps = seed_candidates() if candidates is None else np.asarray(list(candidates), dtype=float)
    if stps.size == 0:
        raise ControlError("tune_stp: no candidates given")
    for stp in stps:
        if not (math.isfinite(stp) and 0 < stp <= 1):
            raise ControlError(f"tune_stp: candidate stp {stp} is not in (0, 1]")
    if workers is not None and int(workers) < 1:
        raise ControlError(f"tune_stp: workers must be >= 1, got {workers}")
    if noise_runs < 1:
        raise ControlError(f"tune_stp: noise_runs must be >= 1, got {noise_runs}")
    dt = scenario.simulation.dt_s
    spacing = float(s_m[-1]) / (len(s_m) - 1) if s_m[-1] > 0 else path.sample_spacing_m
    base = control_params(scenario.vehicle, scenario.controller, dt, STP_MAX, spacing)
    mu = scenario.events.dry_mu if mu is None else float(mu)
    noisy = position_sigma_m > 0 or heading_sigma_rad > 0
    seeds = tuple(int(scenario.simulation.seed) + i for i in range(noise_runs if noisy else 1))

    def job(cands):
        return (_core.KIND_AVATAR, xy, heading, s_m, base, spacing, np.asarray(cands, dtype=float), mu,
                max_ticks_for(path, dt), ABORT_ERROR_M, float(position_sigma_m), float(heading_sigma_rad), seeds)

    if workers is None:
        workers = DEFAULT_WORKERS
    rows: list = []
    todo = stps
    n_workers = 1 if workers is None else int(workers)
    if workers is None:
        rows += _run_chunk(job(stps[:1]))          # the first call may load the compiled kernels
        t_probe = time.perf_counter()
        rows += _run_chunk(job(stps[1:2]))
        todo = stps[2:]
        estimate_s = (time.perf_counter() - t_probe) * len(todo)
        if estimate_s > POOL_MIN_SECONDS:
            n_workers = os.cpu_count() or 1
    n_workers = max(1, min(n_workers, len(todo)))
    if len(todo) and n_workers == 1:
        rows += _run_chunk(job(todo))
    elif len(todo):
        # interleaved chunks: short and long look-aheads (fast and slow runs) spread evenly
        chunks = [todo[i::n_workers * 4] for i in range(n_workers * 4)]
        try:
            rows += [r for part in _pool(n_workers).map(_run_chunk, [job(c) for c in chunks if len(c)])
                     for r in part]
        except BrokenProcessPool as e:
            # e.g. a script without `if __name__ == "__main__":` (workers re-import it)
            _POOLS.pop(n_workers, None)
            warnings.warn(f"tune_stp: worker processes failed ({e}); tuning in this process instead",
                          RuntimeWarning, stacklevel=2)
            n_workers = 1
            rows += _run_chunk(job(todo))
    trials = tuple(sorted(
        (StpTrial(stp=stp, max_error_m=mx, rms_error_m=rms, rms_heading_error_rad=rms_h,
                  time_to_goal_s=ticks * dt if ok else math.inf, reached_goal=bool(ok))
         for stp, mx, rms, rms_h, ticks, ok in rows), key=lambda t: t.stp))
    finished = [t for t in trials if t.reached_goal]
    pool_of = finished or list(trials)
    best = min(pool_of, key=lambda t: (t.max_error_m, t.rms_error_m, -t.stp))
    return StpTuning(stp=best.stp, tracking_error_m=best.max_error_m, seconds=time.perf_counter() - t0,
                     table=trials, workers=n_workers)
