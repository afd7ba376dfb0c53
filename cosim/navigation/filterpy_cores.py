"""filterpy's EKF (the reference the fast EKF is checked against) and UKF on the fast EKF's model.

The model, the gating and the ``update_*`` answers are those of :mod:`cosim.navigation.filters`.
filterpy (with the scipy.stats it loads: about 1 s) is imported only when a run picks one of these.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter, MerweScaledSigmaPoints, UnscentedKalmanFilter

from cosim.world.state import wrap_angle


def _residual_pose(a, b):
    y = np.subtract(a, b)
    y[-1] = wrap_angle(float(y[-1]))
    return y


def process_noise(theta: float, q_along: float, q_theta: float) -> np.ndarray:
    """G diag(q_along, q_theta) G^T for heading ``theta`` (see the module docstring)."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c * c * q_along, c * s * q_along, 0.0], [c * s * q_along, s * s * q_along, 0.0],
                     [0.0, 0.0, q_theta]])


_H_POSE = np.eye(3)
_H_HEADING = np.array([[0.0, 0.0, 1.0]])


def _mahalanobis2(y: np.ndarray, S: np.ndarray) -> float:
    return float(y @ np.linalg.solve(S, y))


class _ModelEKF(ExtendedKalmanFilter):
    """filterpy's EKF with the odometry model as its state transition."""

    def predict_x(self, u=0):
        n_m, dtheta = u
        th = self.x[2]
        self.x = np.array([self.x[0] + n_m * math.cos(th), self.x[1] + n_m * math.sin(th), th + dtheta])


class _FilterpyCore(ABC):
    """What filterpy's EKF and UKF share here: state access, reset, gating and the update calls."""

    kf = None

    def reset(self, x0, P0) -> None:
        self.kf.x = np.array([float(x0[0]), float(x0[1]), wrap_angle(float(x0[2]))])
        self.kf.P = np.array(P0, float)

    @property
    def x(self) -> np.ndarray:
        return self.kf.x.copy()

    @property
    def heading(self) -> float:
        return float(self.kf.x[2])

    @property
    def P(self) -> np.ndarray:
        return self.kf.P.copy()

    @abstractmethod
    def _update(self, z: np.ndarray, R: np.ndarray, heading_only: bool) -> None:
        """The filter's own measurement update with ``z`` and its covariance ``R``: the full pose (x, y,
        theta) or, with ``heading_only``, the heading alone."""
        ...

    def update_pose(self, z, r0: float, r1: float, r2: float, gate_d2: float) -> float:
        R = np.diag([r0, r1, r2])
        z = np.asarray(z, float)
        d2 = _mahalanobis2(_residual_pose(z, self.kf.x), self.kf.P + R)
        if d2 <= gate_d2:
            self._update(z, R, heading_only=False)
            self.kf.x[2] = wrap_angle(self.kf.x[2])
        return d2

    def update_heading(self, z_theta: float, r2: float, gate_d2: float) -> float:
        y = wrap_angle(z_theta - self.kf.x[2])
        d2 = y * y / (self.kf.P[2, 2] + r2)
        if d2 <= gate_d2:
            self._update(np.array([z_theta]), np.array([[r2]]), heading_only=True)
            self.kf.x[2] = wrap_angle(self.kf.x[2])
        return d2


class FilterpyEKF(_FilterpyCore):
    """filterpy.kalman.ExtendedKalmanFilter used as documented (the reference the fast EKF is checked against)."""

    name = "ekf_filterpy"

    def __init__(self, x0, P0):
        self.kf = _ModelEKF(dim_x=3, dim_z=3)
        self.reset(x0, P0)

    def predict(self, n_m: float, dtheta_rad: float, q_along: float, q_theta: float) -> None:
        th = self.kf.x[2]
        self.kf.F = np.array([[1.0, 0.0, -n_m * math.sin(th)], [0.0, 1.0, n_m * math.cos(th)], [0.0, 0.0, 1.0]])
        self.kf.Q = process_noise(th, q_along, q_theta)
        self.kf.predict(u=(n_m, dtheta_rad))
        self.kf.x[2] = wrap_angle(self.kf.x[2])

    def _update(self, z: np.ndarray, R: np.ndarray, heading_only: bool) -> None:
        if heading_only:
            self.kf.update(z, HJacobian=lambda x: _H_HEADING, Hx=lambda x: x[2:3], R=R, residual=_residual_pose)
        else:
            self.kf.update(z, HJacobian=lambda x: _H_POSE, Hx=lambda x: x, R=R, residual=_residual_pose)


def _fx(x, dt, n_m=0.0, dtheta=0.0):
    return np.array([x[0] + n_m * math.cos(x[2]), x[1] + n_m * math.sin(x[2]), x[2] + dtheta])


def _circular_last_mean(sigmas, Wm):
    """Weighted mean with the last component (an angle) averaged on the circle."""
    m = np.dot(Wm, sigmas)
    m[-1] = math.atan2(float(np.dot(Wm, np.sin(sigmas[:, -1]))), float(np.dot(Wm, np.cos(sigmas[:, -1]))))
    return m


class FilterpyUKF(_FilterpyCore):
    """filterpy.kalman.UnscentedKalmanFilter (Merwe scaled sigma points) on the same model."""

    name = "ukf"

    def __init__(self, x0, P0, dt_s: float = 0.1, alpha: float = 0.5, beta: float = 2.0, kappa: float = 0.0):
        points = MerweScaledSigmaPoints(3, alpha=alpha, beta=beta, kappa=kappa, subtract=_residual_pose)
        self.kf = UnscentedKalmanFilter(dim_x=3, dim_z=3, dt=dt_s, hx=lambda x: x, fx=_fx, points=points,
                                        x_mean_fn=_circular_last_mean, z_mean_fn=_circular_last_mean,
                                        residual_x=_residual_pose, residual_z=_residual_pose)
        self.reset(x0, P0)

    def predict(self, n_m: float, dtheta_rad: float, q_along: float, q_theta: float) -> None:
        self.kf.Q = process_noise(self.kf.x[2], q_along, q_theta)
        self.kf.predict(n_m=n_m, dtheta=dtheta_rad)
        self.kf.x[2] = wrap_angle(self.kf.x[2])

    def _update(self, z: np.ndarray, R: np.ndarray, heading_only: bool) -> None:
        self.kf.update(z, R=R, hx=(lambda x: x[2:3]) if heading_only else None)
