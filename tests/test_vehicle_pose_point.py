"""A swapped FMU whose pose is not the rear axle: fmu/vehicle_cg (our simple car built to report its centre of
gravity, lr ahead of the rear axle, with lf and lr instead of one wheelbase L). The scenario says where the
pose is (vehicle.pose_offset_m); the adapter turns it into our rear-axle pose, so the car tracks as ours."""

from __future__ import annotations

import dataclasses
import math

import pytest

from cosim.master import RunOptions, run_scenario
from cosim.scenario import load_scenario, scenario_folder, scenario_from_dict
from cosim.vehicle import FmuInterfaceError, check_vehicle, ensure_fmu, open_fmu
from cosim.vehicle.interface import point_ahead

LF, LR = 1.0, 1.2
START = {"x0": 3.0, "y0": -2.0, "theta0": 0.5}


def manoeuvre(k: int) -> tuple[float, float]:
    return 3.0, (0.3 if k < 50 else -0.2)


@pytest.mark.parametrize("version", [2, 3])
def test_the_adapter_gives_the_rear_axle_pose_of_a_cg_fmu(version):
    ours = open_fmu(ensure_fmu("vehicle", version), parameters={**START, "L": LF + LR})
    cg_kw = dict(parameters=START, variables={"L": ""}, fmu_parameters={"lf": LF, "lr": LR})
    converted = open_fmu(ensure_fmu("vehicle_cg", version), **cg_kw, pose_offset_m=LR)
    raw = open_fmu(ensure_fmu("vehicle_cg", version), **cg_kw)
    try:
        assert (converted.state.x, converted.state.y) == pytest.approx((START["x0"], START["y0"]), abs=1e-12)
        for k in range(200):
            a, b, c = (car.step(*manoeuvre(k), 0.7, 0.1) for car in (ours, converted, raw))
            assert (b.x, b.y, b.theta, b.v) == pytest.approx((a.x, a.y, a.theta, a.v), abs=1e-9)
        # unconverted, the FMU's own pose: the CG of a car whose CG started at our rear axle's start
        rear_x, rear_y = point_ahead(c.x, c.y, c.theta, -LR)
        assert math.hypot(rear_x - c.x, rear_y - c.y) == pytest.approx(LR)
        assert math.hypot(a.x - c.x, a.y - c.y) > 0.5
        # a kidnap puts the rear axle where asked, too
        moved = converted.relocate(10.0, 12.0, 1.0)
        assert (moved.x, moved.y, moved.theta) == pytest.approx((10.0, 12.0, 1.0), abs=1e-12)
    finally:
        for car in (ours, converted, raw):
            car.close()


def test_the_cg_fmu_has_no_single_wheelbase_variable():
    vehicle = scenario_from_dict({"vehicle": {"fmu": "builtin:vehicle_cg"}}).vehicle
    with pytest.raises(FmuInterfaceError, match="has no variable 'L'.*L = \"\" if the FMU has none"):
        check_vehicle(vehicle, build=True)
    mapped = dataclasses.replace(vehicle, variables={"L": ""}, parameters={"lf": LF, "lr": LR}, pose_offset_m=LR)
    assert "interface ok" in check_vehicle(mapped, build=True)


def test_pose_offset_is_bounded_and_finite():
    for bad in (float("nan"), 50.0):
        with pytest.raises(ValueError, match="vehicle.pose_offset_m"):
            scenario_from_dict({"vehicle": {"pose_offset_m": bad}})


def test_a_cg_fmu_tracks_the_track_as_well_as_ours(tmp_path):
    """track_basic with the CG FMU: 0.034 m cross-track RMS with the offset (ours: 0.034 m), 0.15 m without."""
    sc = load_scenario("track_basic")
    figures = {}
    for offset in (1.1, 0.0):
        vehicle = dataclasses.replace(sc.vehicle, fmu="builtin:vehicle_cg", variables={"L": ""},
                                      parameters={"lf": 1.1, "lr": 1.1}, pose_offset_m=offset)
        res = run_scenario(dataclasses.replace(sc, vehicle=vehicle), scenario_folder("track_basic"),
                           RunOptions(transport="inprocess", out=tmp_path / f"run-{offset}", progress=False,
                                      plots=False, animation=False))
        assert res.reached_goal
        figures[offset] = (res.summary["cross_track_error_rms_m"], res.summary["cross_track_error_max_m"])
    rms, worst = figures[1.1]
    assert rms == pytest.approx(0.034, abs=0.004) and worst < 0.1
    rms_raw, worst_raw = figures[0.0]
    assert rms_raw > 0.1 and worst_raw > 0.4            # the 0.16 m / 0.54 m: the pose point matters
