"""Control on the vehicle FMUs (the seed car and the dynamic bicycle), not only the kinematic model.

Each FMU is built on demand (C compiler); the runs are short.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from cosim.control import make_controller
from cosim.control import synthetic as sy
from cosim.control.closed_loop import TrueError
from cosim.scenario import Scenario, load_scenario
from cosim.world.state import EventFlags, Estimate

SC = Scenario()
FRONT_M = SC.vehicle.front_offset_m


def car_scenario(model):
    """The default car, or the heavy dynamic bicycle of scenarios/track_heavy_car.toml (its own names and figures)."""
    if model == "vehicle":
        return SC
    sc = load_scenario("track_heavy_car")
    return dataclasses.replace(sc, vehicle=dataclasses.replace(sc.vehicle, fmu=f"builtin:{model}"))


def fmu_drive(model, path, flags_fn=None, max_time_s=120.0, mu=0.7):
    vehicle_mod = pytest.importorskip("cosim.vehicle")
    sc = car_scenario(model)
    ctrl = make_controller(sc, path, stp=0.05)
    truth = TrueError(ctrl)
    rows = []
    with vehicle_mod.open_vehicle(sc.vehicle, float(path.xy[0, 0]), float(path.xy[0, 1]),
                                  float(path.heading[0])) as car:
        st = car.step(0.0, 0.0, mu, 0.1)
        t = 0.0
        done = False
        while t < max_time_s and not done:
            flags = flags_fn(t, st) if flags_fn else EventFlags()
            cmd = ctrl.step(t, Estimate(x=st.x, y=st.y, theta=st.theta), flags, st.v, st.phi, mu)
            e, _ = truth.errors(st.x, st.y, st.theta)
            rows.append((t, st.x, st.y, st.v, e, cmd.reason))
            done = cmd.done
            st = car.step(cmd.v_cmd, cmd.steer_rate_cmd, mu, 0.1)
            t += 0.1
    return done, st, rows


@pytest.mark.parametrize("model, bound", [("vehicle", 0.06), ("dynamic_bicycle", 0.06)])
def test_avatar_on_the_fmu_tracks_a_u_turn_and_stops_at_the_goal(model, bound):
    path = sy.u_turn_path(radius_m=6.0, straight_m=10.0)
    done, st, rows = fmu_drive(model, path)
    e = np.abs([r[4] for r in rows])
    assert done, model
    assert e.max() < bound, (model, e.max())
    assert math.hypot(st.x - path.xy[-1, 0], st.y - path.xy[-1, 1]) < 0.5
    assert st.v < 0.05


@pytest.mark.parametrize("mu", [0.7, 0.5])
def test_red_light_stop_on_the_fmu(mu):
    path = sy.straight_path(60.0)
    zone = 35.0

    def flags(t, st):
        d = zone - (st.x + FRONT_M)
        red = t < 15.0
        return EventFlags(red_light=red and 0 < d < 12.0, red_light_distance_m=d)

    done, st, rows = fmu_drive("vehicle", path, flags_fn=flags, mu=mu)
    t = np.array([r[0] for r in rows])
    front = np.array([r[1] for r in rows]) + FRONT_M
    v = np.array([r[3] for r in rows])
    waiting = (t > 11) & (t < 15)
    assert np.all(v[waiting] < 0.05)
    assert np.all((zone - front[waiting] >= 0) & (zone - front[waiting] <= 1.0))
    assert np.all(front[t < 15] < zone)
    assert done
