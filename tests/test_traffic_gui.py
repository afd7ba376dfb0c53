"""`--gui` for real: sumo-gui over TraCI on a virtual display (Xvfb), the ego highlighted and followed.

Runs where Xvfb is installed (`apt-get install xvfb`; `.ci/run` installs it and sets COSIM_REQUIRE_XVFB=1,
under which a missing Xvfb fails instead of skipping).
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent

if shutil.which("Xvfb") is None:
    if os.environ.get("COSIM_REQUIRE_XVFB") == "1":   # .ci/run installs it: there, missing is a failure
        pytest.fail("Xvfb is not installed but COSIM_REQUIRE_XVFB=1 (apt-get install xvfb)", pytrace=False)
    pytest.skip("Xvfb is not installed (apt-get install xvfb)", allow_module_level=True)


@pytest.fixture()
def virtual_display(monkeypatch):
    """An Xvfb display of our own (a free number), stopped after the test."""
    n = next(i for i in range(91, 200) if not Path(f"/tmp/.X11-unix/X{i}").exists() and not Path(f"/tmp/.X{i}-lock").exists())
    proc = subprocess.Popen(["Xvfb", f":{n}", "-screen", "0", "1280x1024x24", "-nolisten", "tcp"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 10
        while not Path(f"/tmp/.X11-unix/X{n}").exists():
            assert proc.poll() is None and time.monotonic() < deadline, "Xvfb did not start"
            time.sleep(0.05)
        monkeypatch.setenv("DISPLAY", f":{n}")
        yield f":{n}"
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def test_sumo_gui_runs_with_the_ego_highlighted_and_tracked(virtual_display, tmp_path):
    from cosim.scenario import scenario_from_dict
    from cosim.traffic import SumoBridge, require_display
    from cosim.traffic.sumo_types import EGO_ID
    from cosim.world.grid import OccupancyGrid
    from cosim.world.state import VehicleState

    from cosim.traffic.display import x_display_answers

    assert x_display_answers(virtual_display)
    require_display()
    grid = OccupancyGrid.load(ROOT / "maps" / "track")
    sc = scenario_from_dict({"map": "track", "traffic": {"vehicles_per_hour": 0.0, "persons_per_hour": 0.0}})
    path = np.array([[15.0, 60.0 + i] for i in range(0, 100, 2)], float)
    shot = tmp_path / "gui.png"
    with SumoBridge(ROOT / "sumo_nets" / "track" / "track.net.xml", grid, sc, gui=True) as b:
        b.start(path, VehicleState(x=15.0, y=60.0, theta=math.pi / 2, v=3.0))
        assert b.api.__name__ == "traci"
        for k in range(20):
            b.step()
            b.move_ego(VehicleState(x=15.0, y=60.0 + 0.3 * (k + 1), theta=math.pi / 2, v=3.0))
        assert b.api.gui.getTrackedVehicle("View #0") == EGO_ID
        b.api.gui.setZoom("View #0", 800)
        b.api.gui.screenshot("View #0", str(shot))
        b.step()   # the screenshot is written at the next step
        ego_xy = b.api.vehicle.getPosition(EGO_ID)
    assert abs(ego_xy[1] - 66.0) < 3.0   # moved to the given pose, through TraCI
    img = cv2.imread(str(shot))
    assert img is not None and img.shape[0] > 50
    b_, g_, r_ = (img[..., i].astype(int) for i in range(3))
    assert np.count_nonzero((r_ > 200) & (g_ < 80) & (b_ < 80)) > 20   # the ego (red, highlighted) is in view
