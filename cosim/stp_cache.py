"""The avatar controller's stp for a run: the scenario's number, or tuned once and cached on disk.

Tuning (cosim.control.tune_stp) is pure and takes seconds; this adapter keeps
its result under runs/.cache/stp/, keyed by the path and the scenario
(cosim.control.tuning_key), so the next run of the same plan reads it back.
"""

from __future__ import annotations

import json
import os
import tempfile
from typing import Any

from cosim import paths
from cosim.control import tune_stp, tuning_key
from cosim.scenario import Scenario
from cosim.world.state import ReferencePath


def tuned_stp(path: ReferencePath, sc: Scenario, cache: bool = True) -> tuple[float | None, dict[str, Any]]:
    """stp for the avatar controller: the scenario's number, or tuned (cached by path and scenario) for "auto"."""
    cfg = sc.controller
    if cfg.kind != "avatar":
        return None, {"stp": None, "source": f"not used by {cfg.kind}"}
    if cfg.stp != "auto":
        return float(cfg.stp), {"stp": float(cfg.stp), "source": "scenario"}
    key = tuning_key(path, sc)
    cache_file = paths.RUNS_DIR / ".cache" / "stp" / f"{key}.json"
    if cache and cache_file.is_file():
        try:
            d = json.loads(cache_file.read_text())
            return float(d["stp"]), {**d, "source": "cache"}
        except (ValueError, KeyError):
            pass
    res = tune_stp(path, sc)
    d = {"stp": float(res.stp), "tracking_error_m": float(res.tracking_error_m), "seconds": float(res.seconds)}
    if cache:  # written whole then renamed: parallel runs never read half a file
        cache_file.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=cache_file.parent, suffix=".tmp")
        with os.fdopen(fd, "w") as f:
            f.write(json.dumps(d))
        os.replace(tmp, cache_file)
    return float(res.stp), {**d, "source": "tuned"}
