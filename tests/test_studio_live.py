"""`cosim run --live`: the run's frames on its own bus, sealed with its secret; pause, step and resume from a
viewer; a stranger's frames and requests are dropped; the live files are removed when the run ends."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import msgpack
import pytest

from cosim.bus.auth import SECRET_FILE_NAME, Sealer, new_secret, read_secret_file
from cosim.bus.live import LIVE_CONTROL, LIVE_FILE_NAME, LiveBus, LiveViewer

pytestmark = pytest.mark.slow
PROJECT = Path(__file__).resolve().parent.parent


def _wait(pred, timeout_s=60.0):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(0.02)
    return False


def test_live_frames_pause_step_and_end(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "cosim.cli", "run", "track_basic", "--transport", "inprocess",
                             "--live", "--live-wait", "60", "--out", str(out), "--no-animation", "--no-plots",
                             "--no-progress"],
                            env={**os.environ, "PYTHONPATH": str(PROJECT)}, stdout=open(tmp_path / "run.log", "w"),
                            stderr=subprocess.STDOUT)
    try:
        assert _wait(lambda: (out / LIVE_FILE_NAME).is_file() or proc.poll() is not None), "no live.json"
        bus = LiveBus.read(out)
        assert bus.endpoint.startswith("tcp/127.0.0.1:")
        secret = read_secret_file(out / SECRET_FILE_NAME)
        msgs: list[dict] = []
        viewer = LiveViewer(bus, secret, msgs.append)
        assert viewer.wait_matched(5.0)
        viewer.control(mode="pause")

        def ticks() -> list[int]:
            return [m["tick"] for m in msgs if m["kind"] == "tick"]

        def paused_at() -> list[int]:
            return [m["tick"] for m in msgs if m["kind"] == "pace" and m["mode"] == "pause"]

        # the run says the tick it holds at, after that tick's frame
        assert _wait(lambda: paused_at()), [m["kind"] for m in msgs]
        held = paused_at()[0]
        assert ticks()[-1] == held
        time.sleep(0.5)  # (nothing must happen: a wait that cannot fail under load)
        assert ticks()[-1] == held, "the run went on while paused"
        # a request sealed with another secret is ignored: the run stays paused
        viewer._pub.put(Sealer(new_secret(), LIVE_CONTROL).seal(msgpack.packb({"mode": "fast"})))
        time.sleep(0.5)
        assert ticks()[-1] == held and paused_at() == [held]
        viewer.control(step=2)  # two ticks, then held again: the run says where
        assert _wait(lambda: len(paused_at()) == 2), (held, ticks()[-5:], paused_at())
        assert paused_at() == [held, held + 2] and ticks()[-3:] == [held, held + 1, held + 2]
        time.sleep(0.5)
        assert ticks()[-1] == held + 2
        viewer.control(mode="fast")
        assert _wait(lambda: msgs and msgs[-1]["kind"] == "end", 120.0)
        assert msgs[-1]["reached_goal"] is True and msgs[-1]["end_reason"] == "goal"
        ticks = [m for m in msgs if m["kind"] == "tick"]
        last = ticks[-1]
        assert last["done"] and last["reason"] == "goal" and abs(last["pose"][0] - 100.0) < 1.0
        assert len(last["cov_xy"]) == 2 and last["car"]["wheelbase_m"] == 2.2 and 0 < last["energy_J"] < 5e6
        paths = [m for m in msgs if m["kind"] == "path"]
        assert paths and len(paths[0]["xy"]) > 100 and len(paths[0]["v_hat"]) == len(paths[0]["xy"])
        assert [m["tick"] for m in ticks] == sorted(m["tick"] for m in ticks) and viewer.dropped == 0
        viewer.close()
        assert proc.wait(60) == 0, (tmp_path / "run.log").read_text()
        assert not any((out / f).exists() for f in (LIVE_FILE_NAME, SECRET_FILE_NAME, "live_users"))
        assert (out / "summary.json").is_file()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
