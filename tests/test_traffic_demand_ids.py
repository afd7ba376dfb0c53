"""The ids the bridge gives its own trips and walkers stay clear of the ids in the files SUMO loaded (a map's
SUMO material, the scenario's route file), on real SUMO."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.scenario import scenario_from_dict
from cosim.traffic import SumoBridge
from cosim.traffic.sumo_demand import free_id_prefix
from cosim.world.grid import OccupancyGrid
from cosim.world.state import VehicleState
from cosim.world.sumo_import import import_sumocfg
from cosim.world.sumo_material import load_sumo_material, sumo_object_ids

from sumo_helpers import grid_demand, write_sumocfg

#: a route file whose ids are the bridge's usual ones: veh0 departs late (after the bridge has added many
#: trips), veh1 early, ped0 walks, and a route named as the bridge names its trips' routes
CLASHING_ROUTES = """<routes>
    <route id="r_veh2" edges="A1B1 B1C1"/>
    <vehicle id="veh1" depart="1.00" route="r_veh2"/>
    <vehicle id="veh0" depart="20.00"><route edges="B2B1 B1B0"/></vehicle>
    <person id="ped0" depart="2.00"><walk edges="A0B0 B0C0"/></person>
</routes>
"""


def test_free_id_prefix_keeps_the_usual_one_unless_an_id_is_taken():
    assert free_id_prefix("veh", []) == "veh"
    assert free_id_prefix("veh", ["veh", "veh.0", "vehicle1", "cfgcar3", "r_ped0"]) == "veh"  # none is veh<digits>
    assert free_id_prefix("veh", ["veh0"]) == "cosim_veh"
    assert free_id_prefix("veh", ["r_veh12"]) == "cosim_veh"
    assert free_id_prefix("veh", ["veh3", "cosim_veh0"]) == "cosim2_veh"


@pytest.fixture(scope="module")
def clash_map(tmp_path_factory):
    folder = grid_demand(tmp_path_factory.mktemp("clash"), end_s=60.0)
    (folder / "mine.rou.xml").write_text(CLASHING_ROUTES)
    return import_sumocfg(write_sumocfg(folder, routes="cars.rou.xml,mine.rou.xml,walks.rou.xml"), "clash",
                          out_root=folder / "out")


def test_a_route_file_with_a_veh0_keeps_its_cars_and_the_bridge_names_its_own_otherwise(clash_map):
    material = load_sumo_material(clash_map.net_file)
    assert {"veh0", "veh1", "ped0", "r_veh2"} <= sumo_object_ids(material.files)
    sc = scenario_from_dict({"traffic": {"vehicles_per_hour": 3600.0, "persons_per_hour": 3600.0},
                             "simulation": {"seed": 5}})
    grid = OccupancyGrid.load(clash_map.map_dir)
    vehicles: dict[str, float] = {}  # id -> first time seen
    persons: dict[str, float] = {}
    routes: dict[str, tuple[str, ...]] = {}
    with SumoBridge(clash_map.net_file, grid, sc, extra_sumo_args=tuple(material.sumo_args())) as b:
        b.start(np.array([[20.0, 98.4], [180.0, 98.4]]), VehicleState(x=20.0, y=98.4, theta=0.0))
        for _ in range(300):
            snap = b.step()
            for v in snap.vehicle_ids:
                vehicles.setdefault(v, snap.time_s)
            for p in snap.person_ids:
                persons.setdefault(p, snap.time_s)
            for v in ("veh0", "veh1"):
                if v in snap.vehicle_ids:
                    routes[v] = tuple(b.api.vehicle.getRoute(v))
    own_cars = sorted(v for v in vehicles if v.startswith("cosim_veh"))
    own_walkers = sorted(p for p in persons if p.startswith("cosim_ped"))
    assert len(own_cars) >= 10 and len(own_walkers) >= 5, (sorted(vehicles), sorted(persons))
    assert not any(v.startswith("veh") and v[3:].isdigit() and v not in ("veh0", "veh1") for v in vehicles)
    # the file's veh0 departs at 20 s, after the bridge added its trips, and drives the file's route
    assert vehicles["veh0"] >= 20.0 and routes["veh0"] == ("B2B1", "B1B0")
    assert vehicles["veh1"] < 5.0 and routes["veh1"] == ("A1B1", "B1C1") and "ped0" in persons
    assert sum(v.startswith("cfgcar") for v in vehicles) >= 5  # the rest of the material runs as well
