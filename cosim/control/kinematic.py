"""The seed's kinematic "simple car" (C1) as a small class, for tests, tuning and benchmarks.

Not the vehicle FMU: no energy, no tyre model. The speed follows the command
within the acceleration limit and the braking limit mu*g; the wheel angle
integrates the rate command within the rate and angle limits; the heading
uses the wheel angle before the step, as the seed. The seed holds the new
speed over the tick; ``speed_ramp=True`` moves at the mean of the old and new
speed instead, as the vehicle FMU (whose speed ramps within the step) does.
"""

from __future__ import annotations

import numpy as np

from cosim.control import _core
from cosim.scenario import VehicleConfig
from cosim.world.state import VehicleState, wrap_angle


class KinematicCar:
    """Rear-axle pose (x, y, theta), wheel angle phi, speed v; ``step`` advances dt."""

    def __init__(self, x: float, y: float, theta: float, *, vehicle: VehicleConfig | None = None,
                 dt_s: float = 0.1, phi: float = 0.0, v: float = 0.0, speed_ramp: bool = False):
        vehicle = vehicle or VehicleConfig()
        self.vehicle = vehicle
        self.dt_s = float(dt_s)
        self._p = np.zeros(_core.N_PARAMS)
        self._p[_core.P_DT] = self.dt_s
        self._p[_core.P_WHEELBASE] = vehicle.wheelbase_m
        self._p[_core.P_PHI_MAX] = vehicle.max_steer_rad
        self._p[_core.P_RATE_MAX] = vehicle.max_steer_rate_radps
        self._p[_core.P_ACCEL] = vehicle.max_accel_mps2
        self._p[_core.P_SPEED_RAMP] = 1.0 if speed_ramp else 0.0
        self.x, self.y, self.theta = float(x), float(y), wrap_angle(theta)
        self.phi, self.v = float(phi), float(v)
        self.distance_m = 0.0

    @classmethod
    def on_path_start(cls, path, *, vehicle: VehicleConfig | None = None, dt_s: float = 0.1,
                      speed_ramp: bool = False) -> "KinematicCar":
        """A standing car on the first sample of a path, with its heading."""
        return cls(float(path.xy[0, 0]), float(path.xy[0, 1]), float(path.heading[0]), vehicle=vehicle, dt_s=dt_s,
                   speed_ramp=speed_ramp)

    def step(self, v_cmd: float, steer_rate_cmd: float, mu: float = 0.7) -> VehicleState:
        x0, y0 = self.x, self.y
        self.x, self.y, self.theta, self.phi, self.v = _core.car_step(
            self.x, self.y, self.theta, self.phi, self.v, float(v_cmd), float(steer_rate_cmd), float(mu), self._p)
        self.distance_m += float(np.hypot(self.x - x0, self.y - y0))
        return self.state

    @property
    def state(self) -> VehicleState:
        return VehicleState(x=self.x, y=self.y, theta=self.theta, phi=self.phi, v=self.v)

    def front_xy(self, offset_m: float | None = None) -> np.ndarray:
        """The front-centre point (seed: L + front overhang ahead of the rear axle)."""
        d = self.vehicle.front_offset_m if offset_m is None else offset_m
        return np.array([self.x + d * np.cos(self.theta), self.y + d * np.sin(self.theta)])
