"""An all-way stop on a real SUMO net (issue 12): the ego makes a full stop at the line, and goes when the
junction is clear, with a SUMO car arriving on the cross road. A 3 x 3 netgenerate grid whose junctions are
all ``allway_stop`` (link state 'w'), real SUMO, real FMU, in process."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.master import RunOptions, run_scenario
from cosim.report.runlog import read_log
from cosim.scenario import scenario_from_dict
from cosim.world.sumo_import import import_net
from sumo_helpers import netgenerate

#: the eastbound lane A1B1_0 (y = 98.4) ends at the stop line of the centre junction B1
STOP_LINE_X_M = 92.8
#: rear axle to the car's front (wheelbase + front overhang of the default car)
FRONT_OFFSET_M = 2.8
#: the ego stands when slower than this (m/s)
STANDING_MPS = 0.1

#: a car from the north (B2) through B1 to the south (B0), arriving at B1 about when the ego does
CROSS_ROUTES = """<routes>
    <vehicle id="cross" depart="DEPART" departSpeed="max">
        <route edges="B2B1 B1B0"/>
    </vehicle>
</routes>
"""


def allway_scenario(map_dir, routes):
    return scenario_from_dict({
        "name": "allway_stop", "map": str(map_dir),
        "route": {"checkpoints": [[15.0, 98.4], [180.0, 98.4]], "start_heading_deg": 0.0, "end_heading_deg": 0.0},
        "traffic": {"vehicles_per_hour": 0.0, "persons_per_hour": 0.0, "route_file": str(routes)},
        "simulation": {"seed": 1, "end_time_s": 120.0}})


class CrossWatch:
    """Per tick: the ego's x and SUMO's speed and position of the cross-road car (nan while it is not there)."""

    def __init__(self):
        self.ego_x, self.cross_xy, self.cross_v, self.link_state = [], [], [], []

    def __call__(self, master, tick, phase):
        if phase != "traffic":
            return
        api = master.bridge.api
        there = "cross" in set(api.vehicle.getIDList())
        self.ego_x.append(master.state.x)
        self.cross_xy.append(api.vehicle.getPosition("cross") if there else (np.nan, np.nan))
        self.cross_v.append(api.vehicle.getSpeed("cross") if there else np.nan)
        link = master.snapshot.ego_link
        self.link_state.append(link.state if link is not None else "")


@pytest.fixture(scope="module")
def allway_map(tmp_path_factory):
    folder = tmp_path_factory.mktemp("allway")
    net = netgenerate(folder / "allway.net.xml", "--grid", "--grid.number", "3", "--grid.length", "100",
                      "--default.lanenumber", "1", "--default-junction-type", "allway_stop", "--seed", "1")
    return import_net(net, "allway", out_root=folder / "out"), folder


#: the cross road's stop line of B1 (lane B2B1_0 ends at y = 107.2); the ego's lane is y = 98.4 +- 1.6
CROSS_STOP_LINE_Y_M = 107.2


@pytest.mark.parametrize("depart_s, first", [(8.0, "ego"), (6.5, "cross")])
def test_at_an_all_way_stop_the_ego_stops_fully_at_the_line_then_goes_in_turn(allway_map, tmp_path, depart_s, first):
    """The car from the north departs so that it reaches its stop line just after the ego has come to a stand
    (SUMO lets the ego go first and the car waits) or just before (the car goes first and the ego waits)."""
    m, folder = allway_map
    routes = folder / f"cross_{depart_s:g}.rou.xml"
    routes.write_text(CROSS_ROUTES.replace("DEPART", f"{depart_s:g}"))
    watch = CrossWatch()
    res = run_scenario(allway_scenario(m.map_dir, routes), tmp_path,
                       RunOptions(transport="inprocess", out=tmp_path / "run", progress=False, plots=False,
                                  animation=False, tick_observer=watch))
    s = res.summary
    assert s["end_reason"] == "goal" and s["reached_goal"], (s["end_reason"], s["warnings"])
    assert s["contacts"] == [] and s["collisions"] == 0
    assert s["sumo_ego_collisions"]["count"] == 0
    assert "w" in watch.link_state                   # SUMO's all-way-stop link state
    log = read_log(tmp_path / "run" / "log.csv")
    front = log["x_m"] + FRONT_OFFSET_M
    v = log["v_mps"]
    # the full stop: standing with the front at the line (0.5 m margin, reached within 1.5 m), before entering
    entered = int(np.argmax(front > STOP_LINE_X_M))
    at_line = (front[:entered] > STOP_LINE_X_M - 0.5 - 1.5 - 0.3) & (front[:entered] <= STOP_LINE_X_M)
    assert at_line.any() and float(v[:entered][at_line].min()) < STANDING_MPS
    assert "stop_link" in set(log["reason"][:entered])
    # then it goes: through the junction at speed
    assert float(v[entered:entered + 40].max()) > 3.0
    # the order: the ego's ticks line up with the watch's (one per traffic phase)
    n = min(len(front), len(watch.cross_xy))
    cross_y = np.array([p[1] for p in watch.cross_xy[:n]], float)
    ego_clear = int(np.argmax(log["x_m"][:n] - 1.0 > 98.4 + 0.9))     # its rear past the cross lane's far side
    car_in = int(np.argmax(cross_y < 98.4 + 1.6 + 0.9))               # the car's front into the ego's lane
    assert ego_clear > 0 and car_in > 0
    if first == "ego":
        assert ego_clear < car_in
        # the car stood at its stop line while the ego made its full stop and crossed
        stood = (np.abs(cross_y - CROSS_STOP_LINE_Y_M) < 0.5) & (np.array(watch.cross_v[:n]) < 0.1)
        assert stood[entered - 5:entered].all()
    else:
        assert car_in < entered < ego_clear
