"""The package's import structure is the one DESIGN draws: imports run one way, and there are no cycles.

Read from the source with ``ast`` (every import, module level or inside a function), so a new
module that breaks the direction fails here, naming the import.
"""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "cosim"

#: each part and the parts it may import (besides itself). The order of DESIGN:
#: cli -> studio, sweep -> master -> bus, traffic, vehicle, report -> guidance, navigation, control -> world
BASE = {"errors", "paths", "cosim"}
ALGORITHMS = BASE | {"world", "scenario"}
ADAPTERS = ALGORITHMS | {"guidance", "navigation", "control"}
LOOP = ADAPTERS | {"bus", "traffic", "vehicle", "report", "master", "tick_rules", "run_identity", "stp_cache",
                   "lane_cache", "run_guard", "node_inputs"}
ALLOWED = {
    "errors": set(), "paths": set(), "cosim": BASE,
    "world": BASE, "scenario": BASE,
    "guidance": ALGORITHMS, "navigation": ALGORITHMS, "control": ALGORITHMS,
    # the bus's LaneFiles reads the lane cache, as its GridFiles opens the map's files
    "bus": ADAPTERS | {"lane_cache"}, "traffic": ADAPTERS, "vehicle": ADAPTERS, "report": ADAPTERS | {"lane_cache"},
    "master": LOOP, "node_inputs": ADAPTERS | {"bus", "lane_cache"}, "tick_rules": LOOP, "run_identity": LOOP, "stp_cache": LOOP, "lane_cache": ALGORITHMS,
    "run_guard": BASE,
    "sweep": LOOP, "studio": LOOP | {"sweep"},
    "cli": LOOP | {"sweep", "studio"},
}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports() -> tuple[dict[str, set[str]], dict[str, set[str]], set[str]]:
    """(module-level imports, all imports, every module) between the package's own modules."""
    modules = {_module_name(p): p for p in PACKAGE.rglob("*.py")}
    top: dict[str, set[str]] = defaultdict(set)
    every: dict[str, set[str]] = defaultdict(set)
    for name, path in modules.items():
        tree = ast.parse(path.read_text(), str(path))
        at_top = {id(n) for n in tree.body}
        for node in ast.walk(tree):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                # `from pkg import sub` imports the submodule, `from mod import name` the module
                targets = [f"{node.module}.{a.name}" if f"{node.module}.{a.name}" in modules else node.module
                           for a in node.names]
            for t in targets:
                if t in modules and t != name:
                    every[name].add(t)
                    if id(node) in at_top:
                        top[name].add(t)
    return top, every, set(modules)


def _part(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "cosim"


def test_imports_run_the_way_design_draws_them():
    _, every, modules = _imports()
    unknown = sorted({_part(m) for m in modules} - set(ALLOWED))
    assert not unknown, f"parts with no place in the import order yet: {unknown} (add them to ALLOWED)"
    wrong = sorted(f"{a} imports {b}" for a, targets in every.items() for b in targets
                   if _part(a) != _part(b) and _part(b) not in ALLOWED[_part(a)])
    assert not wrong, "imports against DESIGN's direction:\n" + "\n".join(wrong)


def test_no_import_cycles_between_modules():
    top, _, modules = _imports()
    state: dict[str, int] = {}
    cycles: list[list[str]] = []

    def visit(m: str, stack: list[str]) -> None:
        state[m] = 1
        stack.append(m)
        for n in sorted(top.get(m, ())):
            if state.get(n) == 1:
                cycles.append(stack[stack.index(n):] + [n])
            elif n not in state:
                visit(n, stack)
        stack.pop()
        state[m] = 2

    for m in sorted(modules):
        if m not in state:
            visit(m, [])
    assert not cycles, "import cycles:\n" + "\n".join(" -> ".join(c) for c in cycles)


def test_the_traffic_bridge_does_not_load_opencv():
    """The bridge reads the net (world.net_lanes); rasterising, which needs OpenCV, is another module."""
    out = subprocess.run([sys.executable, "-c", "import sys, cosim.traffic.bridge; print('cv2' in sys.modules)"],
                         capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_blas_runs_on_one_thread_unless_the_user_says_otherwise():
    """numpy's and scipy's OpenBLAS workers spin at load (~0.1 s of CPU each): cosim keeps BLAS to the
    thread that calls it, in the master and every node, unless OPENBLAS_NUM_THREADS is set."""
    code = "import os, cosim, numpy, scipy.linalg; print(len(os.listdir('/proc/self/task')))"
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    threads = subprocess.run([sys.executable, "-c", code], env=env, cwd=PACKAGE.parent, capture_output=True,
                             text=True, check=True).stdout.strip()
    assert threads == "1"
    code = "import os, cosim; print(os.environ['OPENBLAS_NUM_THREADS'])"
    mine = subprocess.run([sys.executable, "-c", code], env=dict(env, OPENBLAS_NUM_THREADS="2"), cwd=PACKAGE.parent,
                          capture_output=True, text=True, check=True).stdout.strip()
    assert mine == "2"
