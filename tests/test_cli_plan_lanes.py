"""`cosim plan` in lanes mode on the campus (its SUMO net): table, --json with the grid mode's keys, --plot."""

from __future__ import annotations

import json

from typer.testing import CliRunner

from cosim.cli import app

from test_cli_plan import KEYS


def _scenario(tmp_path, mode: str) -> str:
    sc = tmp_path / f"lanes_{mode}.toml"
    sc.write_text(f'''name = "lanes_{mode}"
map = "campus"
[route]
checkpoints = [[60.0, 147.5], [260.0, 200.0], [190.0, 260.0]]
start_heading_deg = 0.0
end_heading_deg = 180.0
[planner]
mode = "{mode}"
''')
    return str(sc)


def test_plan_lanes_json_has_the_same_keys_as_grid_mode(tmp_path):
    out = {}
    for mode in ("lanes", "grid"):
        res = CliRunner().invoke(app, ["plan", _scenario(tmp_path, mode), "--json"])
        assert res.exit_code == 0, res.output
        out[mode] = json.loads(res.stdout[res.stdout.index("{"):])
    assert list(out["lanes"]) == KEYS == list(out["grid"])
    assert out["lanes"]["on_road"] is True and out["lanes"]["checkpoints_skipped"] == []
    # along the lanes, not across the road: within a few metres of the grid plan's length
    assert abs(out["lanes"]["distance_m"] - out["grid"]["distance_m"]) < 15.0


def test_plan_lanes_table_and_plot(tmp_path):
    png = tmp_path / "p.png"
    res = CliRunner().invoke(app, ["plan", _scenario(tmp_path, "lanes"), "--plot", str(png)])
    assert res.exit_code == 0, res.output
    assert "(lanes mode," in res.stdout and "on road (drivable, not forbidden)        True" in res.stdout
    assert png.is_file() and png.stat().st_size > 20_000


def test_plan_lanes_far_checkpoint_is_a_clear_error(tmp_path):
    sc = tmp_path / "far.toml"
    sc.write_text(open(_scenario(tmp_path, "lanes")).read().replace("[260.0, 200.0]", "[200.0, 200.0]"))
    res = CliRunner().invoke(app, ["plan", str(sc)])
    assert res.exit_code != 0
    msg = str(res.exception)     # main() prints it and exits non-zero (tests/test_cli_errors.py)
    assert "checkpoint 1 at (200.00, 200.00) m is not near any car lane" in msg and str(sc) in msg
    assert "46.2 m away" in msg and "nearest car lane is" in msg
