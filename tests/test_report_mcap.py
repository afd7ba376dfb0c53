"""`cosim export RUN_DIR --mcap`: a real run written as MCAP with Foxglove's schemas, read back with the mcap
reader, every message checked against its schema, and the messages holding the run's own numbers."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from cosim.cli import app
from cosim.master import RunOptions, run_scenario
from cosim.report.mcap_check import McapCheckError, check_mcap, read_messages
from cosim.report.mcap_export import export_mcap
from cosim.report.runlog import read_log
from cosim.scenario import load_scenario

from test_master_loop import scenario_copy

TICKS = 60


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("mcap_run")
    scn = scenario_copy(tmp, "track_basic", events={"kidnap": [{"time_s": 3.0, "to": [11.9, 80.0],
                                                                     "heading_deg": 90.0}]})
    out = tmp / "run"
    # the animation's traffic file (other vehicles, persons, lights) is what the export reads for the traffic
    run_scenario(load_scenario(scn), scn.parent, RunOptions(progress=False, plots=False, animation=True,
                                                             transport="inprocess", out=out, max_ticks=TICKS))
    return out


def test_every_message_matches_its_schema_and_holds_the_run(run_dir):
    path, counts = export_mcap(run_dir)
    checked = check_mcap(path)
    assert {t: n for t, (_, n) in checked.items()} == counts
    names = {t: s for t, (s, _) in checked.items()}
    assert names["/tf"] == "foxglove.FrameTransform" and names["/ego/pose"] == "foxglove.PoseInFrame"
    for topic in ("/ego/footprint", "/plan/path", "/traffic/vehicles", "/traffic/persons", "/lights", "/contacts"):
        assert names[topic] == "foxglove.SceneUpdate", topic
    assert names["/log"] == "cosim.LogRow"
    for topic in ("/tf", "/ego/pose", "/ego/estimate", "/ego/footprint", "/traffic/vehicles", "/log", "/lights"):
        assert counts[topic] == TICKS, topic
    summary = json.loads((run_dir / "summary.json").read_text())
    assert counts["/contacts"] == len(summary["contacts"]) >= 1
    assert counts["/plan/path"] == 1 + len(summary["replans"])      # the plan and the kidnap's replan
    log = read_log(run_dir / "log.csv")
    poses, rows = [], []
    for _, channel, message, decoded in read_messages(path):
        if channel.topic == "/ego/pose":
            poses.append((message.log_time, decoded.pose.position.x, decoded.pose.position.y,
                          decoded.pose.orientation.z, decoded.pose.orientation.w))
        elif channel.topic == "/log":
            rows.append(decoded)
        elif channel.topic == "/contacts":
            c = summary["contacts"][0]
            ent = decoded.entities[0]
            assert message.log_time == round(c["time_s"] * 1e9)
            assert ent.spheres[0].pose.position.x == pytest.approx(c["x_m"])
            assert "road_edge" in ent.texts[0].text
    p = np.array(poses)
    assert np.array_equal(p[:, 0], np.round(log["time_s"] * 1e9))
    assert np.array_equal(p[:, 1], log["x_m"]) and np.array_equal(p[:, 2], log["y_m"])
    assert np.allclose(2 * np.arctan2(p[:, 3], p[:, 4]), log["theta_rad"])
    assert [r["tick"] for r in rows] == list(range(TICKS))
    assert [r["v_mps"] for r in rows] == list(log["v_mps"]) and rows[0]["reason"] == str(log["reason"][0])


def test_a_message_that_breaks_its_schema_is_found(run_dir, tmp_path):
    from foxglove.messages import SceneUpdate
    from mcap.writer import Writer

    bad = tmp_path / "bad.mcap"
    with open(bad, "wb") as f:
        w = Writer(f)
        w.start()
        s = SceneUpdate.get_schema()
        sid = w.register_schema(s.name, s.encoding, s.data)
        cid = w.register_channel("/scene", "protobuf", sid)
        w.add_message(cid, log_time=0, data=SceneUpdate().encode(), publish_time=0)
        w.add_message(cid, log_time=1, data=b"\xff\xff\xff\x01garbage", publish_time=1)
        w.finish()
    with pytest.raises(McapCheckError, match="/scene"):
        check_mcap(bad)


def test_cli_export_writes_and_checks(run_dir, tmp_path):
    out = tmp_path / "x.mcap"
    res = CliRunner().invoke(app, ["export", str(run_dir), "--mcap", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert out.is_file() and "match their schemas" in res.stdout
    res = CliRunner().invoke(app, ["export", str(run_dir)])
    assert res.exit_code == 2 and "--mcap" in res.output
    res = CliRunner().invoke(app, ["export", str(tmp_path), "--mcap"])
    assert res.exit_code != 0 and "not a run folder" in str(res.exception) + res.output
