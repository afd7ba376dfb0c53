"""stp tuning (seed C6): drive the whole path once per candidate look-ahead, keep the least error.

Each candidate runs the compiled whole-path loop (:func:`cosim.control._core.simulate_path`:
the avatar controller on the kinematic car, no events, the estimate = true pose
plus seeded white noise of the seed's EKF output size) — about a millisecond per
candidate on a campus route — and the candidates are spread over worker
processes. The criterion is the seed's: the smallest *maximum* cross-track
error among the runs that reach the goal (the seed aborts at 1, 2, 4 m and
retries; here every candidate sees the same noise sequence, so one pass with a
4 m abort replaces the three). Ties go to the smaller RMS error.

The cache belongs to the caller: key it with :func:`path_hash` (and the
scenario's vehicle and controller sections, which change the result).
"""

from __future__ import annotations

import hashlib
import math
import multiprocessing
import os
import time
from concurrent.futures import ProcessPoolExecutor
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


@dataclass(frozen=True)
class StpTrial:
    """One candidate's whole-path run."""

    stp: float
    max_error_m: float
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


def max_ticks_for(path: ReferencePath, dt_s: float) -> int:
    """Generous tick budget: the whole path at 0.5 m/s plus a minute."""
    return int(math.ceil((path.length_m / 0.5 + 60.0) / dt_s))


def _run_chunk(args) -> list[tuple[float, float, float, float, int, bool]]:
    kind, xy, heading, s_m, base_params, spacing, stps, mu, max_ticks, abort, pos_sigma, head_sigma, seed = args
    out = []
    for stp in stps:
        p = base_params.copy()
        p[_core.P_AHEAD_M] = math.ceil(1.0 / stp - 1e-9) * spacing
        # same noise sequence for every candidate: differences come from stp alone
        res = _core.simulate_path(kind, xy, heading, s_m, p, mu, max_ticks, abort, pos_sigma, head_sigma, seed)
        out.append((float(stp), *res))
    return out


def _pool_context():
    # forkserver: children fork from a clean server, not from a parent that may run SUMO or Zenoh threads
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")


def tune_stp(path: ReferencePath, scenario: Scenario, *, workers: int | None = None,
             candidates=None, mu: float | None = None, position_sigma_m: float = ESTIMATE_SIGMA_M,
             heading_sigma_rad: float = ESTIMATE_SIGMA_RAD) -> StpTuning:
    """Simulate the whole path for each candidate stp and keep the one with the least tracking error.

    workers: processes to use (None = every core; 1 = in this process).
    candidates: stp values (default the seed's 0.001..0.1 step 0.001).
    mu: road friction of the trial runs (default the scenario's dry value).
    position_sigma_m, heading_sigma_rad: noise of the estimate the controller sees (seeded with
    scenario.simulation.seed); 0 for noise-free runs, where the shortest look-ahead always wins.
    """
    t0 = time.perf_counter()
    xy, heading, s_m = path_arrays(path)
    stps = seed_candidates() if candidates is None else np.asarray(list(candidates), dtype=float)
    if stps.size == 0:
        raise ControlError("tune_stp: no candidates given")
    for stp in stps:
        if not (math.isfinite(stp) and 0 < stp <= 1):
            raise ControlError(f"tune_stp: candidate stp {stp} is not in (0, 1]")
    dt = scenario.simulation.dt_s
    spacing = float(s_m[-1]) / (len(s_m) - 1) if s_m[-1] > 0 else path.sample_spacing_m
    base = control_params(scenario.vehicle, scenario.controller, dt, STP_MAX, spacing)
    mu = scenario.events.dry_mu if mu is None else float(mu)
    max_ticks = max_ticks_for(path, dt)
    n_workers = (os.cpu_count() or 1) if workers is None else int(workers)
    if n_workers < 1:
        raise ControlError(f"tune_stp: workers must be >= 1, got {workers}")
    n_workers = min(n_workers, len(stps))
    chunks = [stps[i::n_workers] for i in range(n_workers)]
    jobs = [(_core.KIND_AVATAR, xy, heading, s_m, base, spacing, c, mu, max_ticks, ABORT_ERROR_M,
             float(position_sigma_m), float(heading_sigma_rad), int(scenario.simulation.seed)) for c in chunks]
    if n_workers == 1:
        rows = _run_chunk(jobs[0])
    else:
        with ProcessPoolExecutor(max_workers=n_workers, mp_context=_pool_context()) as pool:
            rows = [r for part in pool.map(_run_chunk, jobs) for r in part]
    trials = tuple(sorted(
        (StpTrial(stp=stp, max_error_m=mx, rms_error_m=rms, rms_heading_error_rad=rms_h,
                  time_to_goal_s=ticks * dt if ok else math.inf, reached_goal=bool(ok))
         for stp, mx, rms, rms_h, ticks, ok in rows), key=lambda t: t.stp))
    finished = [t for t in trials if t.reached_goal]
    pool_of = finished or list(trials)
    best = min(pool_of, key=lambda t: (t.max_error_m, t.rms_error_m, -t.stp))
    return StpTuning(stp=best.stp, tracking_error_m=best.max_error_m, seconds=time.perf_counter() - t0,
                     table=trials, workers=n_workers)
