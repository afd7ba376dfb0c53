"""Seed mode's own statistics (seed-algorithms.md G10 step 8) beside ours: `cosim plan --json` gives them under
``seed_statistics`` with the plan's key names, the table in a second column."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from cosim.cli import app
from cosim.guidance.seed_mode import seed_statistics
from cosim.report.plan_plot import SEED_STATISTICS_KEYS

from test_cli_plan import _scenario


def test_seed_statistics_of_a_straight_path():
    # 20 px east (row fixed) at 0.5 m/px: 10 m; the seed's angles turn counter-clockwise on screen
    px = np.stack([np.linspace(1, 21, 201), np.full(201, 5.0)], -1)
    v_hat = np.full(201, 0.5)
    s = seed_statistics(px, 0.5, v_hat, 20.0, 0.0, 10.0)
    assert list(s) == list(SEED_STATISTICS_KEYS)
    assert s["distance_m"] == pytest.approx(10.0) and s["mean_velocity_kmh"] == pytest.approx(10.0)
    assert s["predicted_duration_s"] == pytest.approx(3.6) and s["speed_kmh"] == pytest.approx(10.0)
    assert s["initial_orientation_error_deg"] == pytest.approx(0.0) and s["final_orientation_error_deg"] == pytest.approx(10.0)
    # up the image (row decreasing) is +90 deg, as the requested angles are
    up = np.stack([np.full(201, 5.0), np.linspace(30, 10, 201)], -1)
    assert seed_statistics(up, 0.5, v_hat, 20.0, 90.0, 90.0)["initial_orientation_error_deg"] == pytest.approx(0.0)


def test_the_seed_takes_the_median_of_the_angles_themselves():
    # a path heading west whose samples wobble across +-180 deg: half the headings are +179, half -179; the
    # seed's median of the angles is 0 (the mean of the two middle ones), 180 deg off the request; ours is 1 deg
    n = 41
    rows = 5.0 + 0.0175 * (np.arange(n) % 2)
    px = np.stack([np.linspace(41, 1, n), rows], -1)
    s = seed_statistics(px, 0.025, np.full(n, 1.0), 20.0, 180.0, 180.0)
    assert s["initial_orientation_error_deg"] == pytest.approx(180.0, abs=0.5)
    from cosim.guidance.metrics import orientation_errors_deg
    xy = np.stack([px[:, 0] * 0.025, -px[:, 1] * 0.025], -1)
    ours, _ = orientation_errors_deg(xy, np.concatenate([[0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))]),
                                     math.pi, math.pi)
    assert ours < 2.0


@pytest.mark.slow
def test_plan_json_and_table_carry_the_seed_s_statistics(tmp_path):
    sc = _scenario(tmp_path, mode="seed")
    res = CliRunner().invoke(app, ["plan", str(sc), "--json"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    seed = data["seed_statistics"]
    assert list(seed) == list(SEED_STATISTICS_KEYS)
    for key in ("distance_m", "predicted_duration_s", "mean_velocity_kmh", "speed_kmh"):
        assert seed[key] == pytest.approx(data[key], rel=1e-9), key     # the same profile, the same figures
    res = CliRunner().invoke(app, ["plan", str(sc)])
    assert "ours" in res.stdout and "seed" in res.stdout
    line = next(ln for ln in res.stdout.splitlines() if "final orientation error" in ln)
    assert len(line.split()) == 7            # label (3 words), ours, unit, seed, unit
    (tmp_path / "grid").mkdir()
    res = CliRunner().invoke(app, ["plan", str(_scenario(tmp_path / "grid", mode="default")), "--json"])
    assert "seed_statistics" not in json.loads(res.stdout)      # only seed mode has the seed's figures


@pytest.mark.slow
def test_on_the_seed_s_ist_campus_the_final_orientation_is_the_seed_s(tmp_path, seed_maps_dir):
    from cosim.world.seed_import import import_seed

    _, _, scen = import_seed(seed_maps_dir / "IST_campus", "IST_campus", tmp_path / "maps", tmp_path / "scenarios",
                             build_net=False)
    res = CliRunner().invoke(app, ["plan", str(scen), "--json"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    seed = data["seed_statistics"]
    assert seed["distance_m"] == pytest.approx(data["distance_m"]) and math.isfinite(seed["predicted_duration_s"])
    assert seed["final_orientation_error_deg"] == pytest.approx(2.80, abs=0.01)
    assert data["final_orientation_error_deg"] == pytest.approx(4.18, abs=0.01)
