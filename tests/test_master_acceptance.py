"""A CI-sized subset of the lanes acceptance (benchmarks/acceptance_lanes.py prints the full tables).

Real SUMO, the real FMU, in-process nodes, the routes picked by the benchmark's seeded script:
quito_10 (its goal lies in a 70-degree bend of a 3.2 m lane, where the body touched the road edge
before the raster's bend bands) and our campus at 300 vehicles/h + 300 persons/h, seed 5 (a SUMO
car ran into the turning ego there once, and the ego hit one on the opposite lane).
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))

import acceptance_lanes  # noqa: E402

#: no acceptance run waits longer for another road user than this (red lights apart)
MAX_WAIT_S = 60.0


def assert_accepted(rows):
    assert rows
    for name, r in rows:
        assert r["reached"], f"{name}: {r['end']}"
        assert r["moving"] == [], f"{name}: contacts while moving {r['moving']}"
        assert r["standing"] == [], f"{name}: contacts while standing {r['standing']}"
        assert r["sumo_collider"] == 0 and r["red"] == 0, name
        assert r["wait"][0] <= MAX_WAIT_S, f"{name}: waited {r['wait']}"


@pytest.mark.slow
def test_an_osm_route_with_its_goal_in_a_sharp_bend(tmp_path, osm_dir):
    rows = acceptance_lanes.osm_set("uce_quito.osm", "quito", 20, 1, tmp_path, pick={"quito_10"})
    assert [n.split()[0] for n, _ in rows] == ["quito_10"]
    assert_accepted(rows)


@pytest.mark.slow
def test_our_campus_in_dense_traffic(tmp_path):
    rows = acceptance_lanes.campus_set(5, tmp_path, pick={"campus_dense_5"})
    assert [n for n, _ in rows] == ["seed 5"]
    assert_accepted(rows)
