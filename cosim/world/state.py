"""Value types that cross part boundaries (vehicle -> sensors -> navigation -> control).

They live in ``world`` because every part may import it and it imports none of
them. SI units; headings in radians, CCW from +x, wrapped to (-pi, pi].
Each type is owned by the part that produces it (named in its docstring).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


_TWO_PI = 2.0 * math.pi


def wrap_angle(a):
    """Wrap radians to (-pi, pi] (scalars or arrays).

    A Python float takes a math-only path (the hot loop calls this every tick; numpy costs
    about 2 us a call) that gives the array path's result to the bit.
    """
    if isinstance(a, float):  # numpy float64 too
        if not math.isfinite(a):
            return math.nan
        w = math.fmod(a + math.pi, _TWO_PI)
        if w < 0.0:
            w += _TWO_PI  # np.mod's sign rule (the divisor's)
        w -= math.pi
        return math.pi if w == -math.pi else w
    w = np.mod(np.asarray(a, dtype=float) + np.pi, 2.0 * np.pi) - np.pi
    w = np.where(w == -np.pi, np.pi, w)
    return float(w) if np.ndim(w) == 0 else w


@dataclass
class VehicleState:
    """True state of the ego car, produced by the vehicle FMU each tick."""

    x: float
    y: float
    theta: float
    phi: float = 0.0
    v: float = 0.0
    a: float = 0.0
    energy_J: float = 0.0
    power_W: float = 0.0


@dataclass
class ReferencePath:
    """The smoothed reference path produced by guidance, one row per sample."""

    SCHEMA_VERSION = 2  # 2: speed_limit_mps

    xy: np.ndarray                 # (N, 2) world metres
    heading: np.ndarray            # (N,) rad
    curvature: np.ndarray          # (N,) 1/m, signed (left positive)
    s_m: np.ndarray                # (N,) arc length from the first sample
    v_hat: np.ndarray | None = None  # (N,) planner's simulated velocity, 1 = map maximum
    checkpoints_xy: np.ndarray | None = None  # (K, 2) checkpoints the path passes
    sample_spacing_m: float = 0.05
    #: (N,) m/s, the speed limit of the lane each sample is on (lanes mode; None: no lane limits)
    speed_limit_mps: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.xy.shape[0])

    @property
    def length_m(self) -> float:
        return float(self.s_m[-1]) if len(self) else 0.0


@dataclass
class JunctionFoe:
    """A vehicle whose way crosses the ego's at the next junction, as SUMO's link logic sees it.

    Distances are metres along each one's route to the conflict area (entry) and past it (exit); negative
    entry = already in it. ``ego_must_yield`` is SUMO's answer to "must the ego respond to this foe".
    """

    foe_id: str
    ego_distance_m: float
    foe_distance_m: float
    ego_exit_distance_m: float
    foe_exit_distance_m: float
    foe_speed_mps: float
    ego_must_yield: bool


@dataclass
class LinkFacts:
    """SUMO's link logic for the ego's next link: what the traffic layer gathers, what control judges.

    ``state`` is SUMO's link state letter: 'M' major (priority), 'm' minor (yield), 's' stop, 'w' all-way
    stop, '=' right before left, 'Z' zipper, 'G'/'g' green (major/minor), 'y'/'Y' amber, 'r'/'u' red, 'o'/'O' off.
    """

    SCHEMA_VERSION = 1

    state: str = ""
    #: from the car's front to the link's stop line, metres along the route (SUMO's own figure)
    distance_m: float = float("inf")
    #: the junction the link crosses and the internal lane it uses (ids as SUMO names them)
    junction_id: str = ""
    via_lane: str = ""
    foes: tuple[JunctionFoe, ...] = ()
    #: persons on, or stepping onto, a crossing the ego's way through the junction passes over
    crossing_person_ids: tuple[str, ...] = ()


@dataclass
class TrafficSnapshot:
    """What SUMO shows at one tick, produced by the traffic bridge."""

    SCHEMA_VERSION = 2  # 2: ego_link, ego_leader_id

    time_s: float = 0.0
    #: light colour per grid light-zone index: 'r', 'y' or 'g' (SUMO's state letter, lower-cased)
    light_states: dict[int, str] = field(default_factory=dict)
    person_ids: tuple[str, ...] = ()
    persons_xy: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    persons_heading: np.ndarray = field(default_factory=lambda: np.zeros(0))
    persons_speed: np.ndarray = field(default_factory=lambda: np.zeros(0))
    vehicle_ids: tuple[str, ...] = ()
    #: (V, 4, 2) corners of each other vehicle's footprint, world metres
    vehicle_footprints: np.ndarray = field(default_factory=lambda: np.zeros((0, 4, 2)))
    vehicle_speed: np.ndarray = field(default_factory=lambda: np.zeros(0))
    #: SUMO's link logic for the ego's next link (None: no link ahead, on a junction already, or no SUMO)
    ego_link: LinkFacts | None = None
    #: SUMO's leader of the ego on its route ('' when none within 50 m)
    ego_leader_id: str = ""


@dataclass
class EventFlags:
    """Flags and distances the sensors raise for control (distances in metres ahead, inf = none)."""

    #: layout version on the bus (2: vehicle_ahead fields; 3: vehicles_ahead; 4: link)
    SCHEMA_VERSION = 4

    red_light: bool = False
    red_light_distance_m: float = float("inf")
    crosswalk: bool = False
    crosswalk_distance_m: float = float("inf")
    stop_sign: bool = False
    stop_sign_distance_m: float = float("inf")
    person: bool = False
    person_distance_m: float = float("inf")
    obstacle_distance_m: float = float("inf")
    speed_limit: bool = False
    speed_limit_mps: float = float("inf")
    speed_limit_distance_m: float = float("inf")
    inherent_collision: bool = False
    proximity_collision: bool = False
    energy_empty: bool = False
    gps_lost: bool = False
    #: another vehicle's footprint lies in the corridor of the path ahead; distance along the path from the
    #: car's front to its nearest point; its speed along the path there (< 0 when it comes towards the car)
    vehicle_ahead: bool = False
    vehicle_ahead_distance_m: float = float("inf")
    vehicle_ahead_speed_mps: float = 0.0
    #: every vehicle in that corridor, nearest first: ((distance m, speed along the path m/s), ...); the nearest
    #: alone is not enough (a fast one passing alongside at distance 0 would hide a standing one just beyond)
    vehicles_ahead: tuple[tuple[float, float], ...] = ()
    #: SUMO's link logic for the next link on the route (right of way; None: nothing to judge)
    link: LinkFacts | None = None


@dataclass
class Estimate:
    """Navigation's output: pose estimate, covariance and the energy speed cap."""

    x: float
    y: float
    theta: float
    covariance: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))
    speed_cap_mps: float = float("inf")
    kidnap_detected: bool = False
    #: a GPS fix was fused this tick / a fix was rejected by the Mahalanobis gate this tick
    gps_used: bool = False
    gps_rejected: bool = False


@dataclass
class ControlCommand:
    """Control's output for the vehicle."""

    v_cmd: float
    steer_rate_cmd: float
    #: why the speed is what it is ('cruise', 'red_light', 'stop_sign', 'person', 'goal', ...)
    reason: str = "cruise"
    done: bool = False
