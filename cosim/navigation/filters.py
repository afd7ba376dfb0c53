"""The fast EKF for the pose [x, y, theta], unrolled over Python floats.

Its model is the one filterpy's EKF and UKF use too (:mod:`cosim.navigation.filterpy_cores`): the
seed's N2, with the heading predicted from visual odometry instead of the true heading:

    prediction  x' = x + N cos(theta),  y' = y + N sin(theta),  theta' = theta + dtheta
    Jacobian    F = [[1, 0, -N sin(theta)], [0, 1, N cos(theta)], [0, 0, 1]]
    process     P' = F P F^T + G diag(q_along, q_theta) G^T,  G = [[cos, 0], [sin, 0], [0, 1]]
                (the odometry length error acts along the heading, the visual-odometry error on theta)
    measurement GPS + compass, H = I (innovation angle wrapped), or the compass alone.

Each core answers ``update_*`` with the squared Mahalanobis distance of the
innovation and applies the update only when it is within ``gate_d2``, so the
estimator can gate outliers without computing the innovation twice.
"""

from __future__ import annotations

import math

import numpy as np

from cosim.world.state import wrap_angle


class FastEKF:
    """The EKF unrolled over Python floats: a 3x3 symmetric covariance as six numbers."""

    name = "ekf"

    def __init__(self, x0, P0):
        self.reset(x0, P0)

    def reset(self, x0, P0) -> None:
        self.x0, self.x1, self.x2 = float(x0[0]), float(x0[1]), wrap_angle(float(x0[2]))
        P = np.asarray(P0, float)
        self.p00, self.p01, self.p02 = float(P[0, 0]), float(P[0, 1]), float(P[0, 2])
        self.p11, self.p12, self.p22 = float(P[1, 1]), float(P[1, 2]), float(P[2, 2])

    @property
    def x(self) -> np.ndarray:
        return np.array([self.x0, self.x1, self.x2])

    @property
    def heading(self) -> float:
        return self.x2

    @property
    def P(self) -> np.ndarray:
        return np.array([[self.p00, self.p01, self.p02], [self.p01, self.p11, self.p12], [self.p02, self.p12, self.p22]])

    def predict(self, n_m: float, dtheta_rad: float, q_along: float, q_theta: float) -> None:
        s, c = math.sin(self.x2), math.cos(self.x2)
        a, b = -n_m * s, n_m * c
        p00, p01, p02, p11, p12, p22 = self.p00, self.p01, self.p02, self.p11, self.p12, self.p22
        self.p00 = p00 + 2.0 * a * p02 + a * a * p22 + c * c * q_along
        self.p01 = p01 + a * p12 + b * p02 + a * b * p22 + c * s * q_along
        self.p02 = p02 + a * p22
        self.p11 = p11 + 2.0 * b * p12 + b * b * p22 + s * s * q_along
        self.p12 = p12 + b * p22
        self.p22 = p22 + q_theta
        self.x0 += n_m * c
        self.x1 += n_m * s
        self.x2 = wrap_angle(self.x2 + dtheta_rad)

    def update_pose(self, z, r0: float, r1: float, r2: float, gate_d2: float) -> float:
        """GPS (x, y) + compass theta; returns the squared Mahalanobis distance (update applied if <= gate_d2)."""
        y0, y1, y2 = z[0] - self.x0, z[1] - self.x1, wrap_angle(z[2] - self.x2)
        p00, p01, p02, p11, p12, p22 = self.p00, self.p01, self.p02, self.p11, self.p12, self.p22
        s00, s11, s22 = p00 + r0, p11 + r1, p22 + r2
        c00 = s11 * s22 - p12 * p12
        c01 = p02 * p12 - p01 * s22
        c02 = p01 * p12 - p02 * s11
        c11 = s00 * s22 - p02 * p02
        c12 = p01 * p02 - s00 * p12
        c22 = s00 * s11 - p01 * p01
        inv = 1.0 / (s00 * c00 + p01 * c01 + p02 * c02)
        i00, i01, i02, i11, i12, i22 = c00 * inv, c01 * inv, c02 * inv, c11 * inv, c12 * inv, c22 * inv
        w0 = i00 * y0 + i01 * y1 + i02 * y2          # S^-1 y
        w1 = i01 * y0 + i11 * y1 + i12 * y2
        w2 = i02 * y0 + i12 * y1 + i22 * y2
        d2 = y0 * w0 + y1 * w1 + y2 * w2
        if d2 > gate_d2:
            return d2
        # x += P S^-1 y ; P -= P S^-1 P (K = P S^-1)
        self.x0 += p00 * w0 + p01 * w1 + p02 * w2
        self.x1 += p01 * w0 + p11 * w1 + p12 * w2
        self.x2 = wrap_angle(self.x2 + p02 * w0 + p12 * w1 + p22 * w2)
        k00 = p00 * i00 + p01 * i01 + p02 * i02
        k01 = p00 * i01 + p01 * i11 + p02 * i12
        k02 = p00 * i02 + p01 * i12 + p02 * i22
        k10 = p01 * i00 + p11 * i01 + p12 * i02
        k11 = p01 * i01 + p11 * i11 + p12 * i12
        k12 = p01 * i02 + p11 * i12 + p12 * i22
        k20 = p02 * i00 + p12 * i01 + p22 * i02
        k21 = p02 * i01 + p12 * i11 + p22 * i12
        k22 = p02 * i02 + p12 * i12 + p22 * i22
        self.p00 = p00 - (k00 * p00 + k01 * p01 + k02 * p02)
        self.p01 = p01 - (k00 * p01 + k01 * p11 + k02 * p12)
        self.p02 = p02 - (k00 * p02 + k01 * p12 + k02 * p22)
        self.p11 = p11 - (k10 * p01 + k11 * p11 + k12 * p12)
        self.p12 = p12 - (k10 * p02 + k11 * p12 + k12 * p22)
        self.p22 = p22 - (k20 * p02 + k21 * p12 + k22 * p22)
        return d2

    def update_heading(self, z_theta: float, r2: float, gate_d2: float) -> float:
        """Compass alone (no GPS fix this tick)."""
        y = wrap_angle(z_theta - self.x2)
        s = self.p22 + r2
        d2 = y * y / s
        if d2 > gate_d2:
            return d2
        p02, p12, p22 = self.p02, self.p12, self.p22
        g = y / s
        self.x0 += p02 * g
        self.x1 += p12 * g
        self.x2 = wrap_angle(self.x2 + p22 * g)
        self.p00 -= p02 * p02 / s
        self.p01 -= p02 * p12 / s
        self.p02 -= p02 * p22 / s
        self.p11 -= p12 * p12 / s
        self.p12 -= p12 * p22 / s
        self.p22 -= p22 * p22 / s
        return d2
