"""SUMO's frame and ours: angles, the front-bumper reference point, vehicle footprints (pure).

Angles: SUMO's are degrees clockwise from north; ours radians CCW from east:
``theta = pi/2 - radians(angle)``. SUMO positions a vehicle by its front bumper centre; ours is the
rear axle, ``wheelbase + front overhang`` behind it.
"""

from __future__ import annotations

import math

import numpy as np

from cosim.world.state import wrap_angle

#: SUMO's marker for "no value" (e.g. a vehicle that is teleporting)
INVALID_SUMO_VALUE = -1073741824.0


def sumo_angle_to_heading(angle_deg):
    """SUMO angle (deg, clockwise from north) -> heading (rad, CCW from east, wrapped)."""
    return wrap_angle(np.pi / 2 - np.radians(angle_deg))


def heading_to_sumo_angle(theta_rad: float) -> float:
    return float(np.mod(90.0 - math.degrees(theta_rad), 360.0))


def footprints_from_front(front_xy: np.ndarray, heading_rad: np.ndarray, length_m: np.ndarray,
                          width_m: np.ndarray) -> np.ndarray:
    """(V, 4, 2) corners of rectangles given their front-centre point: front-left, front-right, rear-right, rear-left."""
    front_xy = np.asarray(front_xy, float).reshape(-1, 2)
    c, s = np.cos(heading_rad), np.sin(heading_rad)
    fwd = np.stack([c, s], axis=-1)
    left = np.stack([-s, c], axis=-1)
    hw = (0.5 * np.asarray(width_m, float))[:, None]
    ln = np.asarray(length_m, float)[:, None]
    fl = front_xy + hw * left
    fr = front_xy - hw * left
    rr = fr - ln * fwd
    rl = fl - ln * fwd
    return np.stack([fl, fr, rr, rl], axis=1)
