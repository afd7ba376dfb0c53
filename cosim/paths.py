"""Where the project's data folders are (maps, nets, scenarios, FMU sources)."""

from __future__ import annotations

import os
from pathlib import Path

#: Project root: the folder holding maps/, sumo_nets/, scenarios/, fmu/.
#: COSIM_ROOT overrides it (e.g. for an installed package run elsewhere).
PROJECT_ROOT = Path(os.environ.get("COSIM_ROOT", Path(__file__).resolve().parent.parent))
MAPS_DIR = PROJECT_ROOT / "maps"
SUMO_NETS_DIR = PROJECT_ROOT / "sumo_nets"
SCENARIOS_DIR = PROJECT_ROOT / "scenarios"
FMU_DIR = PROJECT_ROOT / "fmu"
FMU_BUILD_DIR = FMU_DIR / "build"
RUNS_DIR = PROJECT_ROOT / "runs"
