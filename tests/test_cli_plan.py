"""`cosim plan SCENARIO [--json] [--plot PATH]` on a small map written to tmp_path."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from cosim.cli import app
from cosim.world.grid import OccupancyGrid

KEYS = ["distance_m", "predicted_duration_s", "mean_velocity_kmh", "speed_kmh",
        "initial_orientation_error_deg", "final_orientation_error_deg", "plan_time_s", "n_samples",
        "sample_spacing_m", "checkpoints_skipped", "on_road"]


def _scenario(tmp_path, checkpoints="[[5.0, 10.0], [45.0, 10.0]]", mode="default"):
    codes = np.zeros((100, 250), np.uint8)
    codes[25:75, 5:245] = 1            # a 10 m x 48 m road, 0.2 m cells
    codes[25:75, 120:125] = 3          # a traffic-light zone across it
    grid = OccupancyGrid(codes, 0.2, (0.0, 19.8), name="strip")
    grid.save(tmp_path / "strip")
    sc = tmp_path / "strip.toml"
    sc.write_text(f'''name = "strip"
map = "strip"
[route]
checkpoints = {checkpoints}
start_heading_deg = 0.0
end_heading_deg = 0.0
[planner]
mode = "{mode}"
''')
    return sc


def test_plan_json_prints_the_design_keys(tmp_path):
    sc = _scenario(tmp_path)
    res = CliRunner().invoke(app, ["plan", str(sc), "--json"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    assert list(data) == KEYS
    assert abs(data["distance_m"] - 40.0) < 0.05
    assert data["on_road"] is True and data["checkpoints_skipped"] == []
    assert data["n_samples"] == 801
    assert not list(tmp_path.glob("*.png"))  # no plot unless asked


@pytest.mark.slow
def test_plan_table_and_plot(tmp_path):
    sc = _scenario(tmp_path, mode="seed")
    out = tmp_path / "plots"
    res = CliRunner().invoke(app, ["plan", str(sc), "--plot", str(out) + "/"])
    assert res.exit_code == 0, res.output
    assert "predicted duration" in res.stdout and "seed mode" in res.stdout
    png = out / "strip_plan.png"
    assert png.is_file() and png.read_bytes()[:4] == b"\x89PNG"
    res = CliRunner().invoke(app, ["plan", str(sc), "--plot", str(tmp_path / "p.png")])
    assert res.exit_code == 0 and (tmp_path / "p.png").is_file()


def test_plan_off_road_checkpoint_exits_2_with_the_fix(tmp_path):
    sc = _scenario(tmp_path, checkpoints="[[5.0, 10.0], [45.0, 1.0]]")
    import subprocess
    import sys
    proc = subprocess.run([sys.executable, "-c", "from cosim.cli import main; main()", "plan", str(sc)],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert "checkpoint 1 at (45.00, 1.00) m is off the road" in proc.stderr


def test_plan_of_an_imported_seed_map_reproduces_the_seed_route(tmp_path, seed_maps_dir):
    """`cosim import seed` + `cosim plan`: the imported scenario (seed mode) gives the seed's stored path."""
    import scipy.io as sio

    from cosim.report.plan_plot import plan_scenario
    from cosim.scenario import load_scenario
    from cosim.world.seed_import import import_seed

    for name, n_samples in (("IST_campus", 7850), ("car_track", 6227)):
        _, _, scen = import_seed(seed_maps_dir / name, name, tmp_path / "maps", tmp_path / "scenarios")
        res = CliRunner().invoke(app, ["plan", str(scen), "--json"])
        assert res.exit_code == 0, res.output
        data = json.loads(res.stdout)
        assert data["n_samples"] == n_samples and data["on_road"] is True
        grid, result = plan_scenario(load_scenario(scen), scen.parent)
        ref = sio.loadmat(seed_maps_dir / name / "sampled_path_0.05_meters.mat")["sampled_path"]
        assert np.abs(result.extras["samples_px"] - ref).max() < 1e-9
        if name == "IST_campus":
            # the report's Table XI distance: 392.42 m (gap * s * cells of the Dijkstra route)
            assert abs(data["distance_m"] - 392.42) < 0.2
