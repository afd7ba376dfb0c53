"""What the sensors report each tick, as plain data (numpy only): the navigation node decodes these without
loading the sensors' numba code, and a reading is the same dataclass on every side of the bus."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cosim.world.state import EventFlags


@dataclass
class CameraDetection:
    """The nearest point of one marked zone (or of the persons) in the camera footprint."""

    code: int
    distance_m: float          # ahead of the car's front, along the car's axis
    lateral_m: float           # left positive
    zone_index: int = 0        # 0 = no zone
    light: str | None = None   # traffic lights: SUMO's colour letter, lower-cased ('r', 'y', 'g', ...)


@dataclass
class LidarReturns:
    """Lidar hits this tick: per hit, the distance to the front-centre point and the code hit."""

    distances_m: np.ndarray = field(default_factory=lambda: np.zeros(0))
    codes: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.uint8))
    points_car: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # relative to the front, car frame

    def nearest_m(self, *codes: int) -> float:
        """Nearest hit among ``codes`` (all solid codes when none given); inf when none."""
        if not len(self.distances_m):
            return float("inf")
        d = self.distances_m if not codes else self.distances_m[np.isin(self.codes, codes)]
        return float(d.min()) if len(d) else float("inf")


@dataclass
class SensorReadings:
    """Everything the sensors report at one tick (SI; headings rad CCW from +x)."""

    tick: int
    time_s: float
    #: GPS fix (x, y) delivered this tick, None when none (breakup, between fixes at a low rate, latency)
    gps_xy: np.ndarray | None
    #: time the delivered fix was measured (earlier than time_s under latency); nan without a fix
    gps_time_s: float
    compass_rad: float
    #: length travelled since the previous tick as the wheels count it (with the seed's drift); < 0 reversing
    odometry_increment_m: float
    #: heading change since the previous tick from visual odometry
    visual_heading_increment_rad: float
    energy_J: float
    speed_mps: float
    camera: list[CameraDetection] = field(default_factory=list)
    lidar: LidarReturns = field(default_factory=LidarReturns)
    flags: EventFlags = field(default_factory=EventFlags)
    #: contact episodes so far (a contact counts once, however many ticks it lasts)
    collisions: int = 0
    #: consecutive ticks of the current contact (0 when free; the seed aborts at 41)
    contact_ticks: int = 0
    #: what the body touches this tick: "road_edge", "vehicle" or "person" ("" when free), and the SUMO id
    #: of the vehicle or person ("" for the road edge)
    contact_kind: str = ""
    contact_other_id: str = ""
    #: the true pose jumped farther than the car can drive in a tick (a kidnap), so odometry counted nothing;
    #: from the truth, for the log: the estimator does not read it (it detects kidnaps from the GPS)
    teleported: bool = False
    #: cumulative odometry position (the seed's x_odo, y_odo)
    odometry_xy: tuple[float, float] = (0.0, 0.0)
