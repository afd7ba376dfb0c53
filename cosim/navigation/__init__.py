"""Navigation: sensor models, state estimation (EKF/UKF), grid sensors, energy speed cap. Pure; imports only world.

    suite = SensorSuite(grid, scenario, path)          # seeded from scenario.simulation.seed
    readings = suite.measure(tick, true_state, snapshot)
    est = make_estimator(scenario, initial_pose=(x, y, theta))
    estimate = est.step(readings)
"""

from cosim.navigation.energy import PathProgress, energy_speed_cap_mps
from cosim.navigation.estimator import FILTERS, Estimator, EstimatorError, make_estimator
from cosim.navigation.filters import FastEKF, FilterpyEKF, FilterpyUKF
from cosim.navigation.footprints import CarGeometry, body_points, camera_points, lidar_points
from cosim.navigation.gps import BreakupZones, GpsFix, GpsReceiver, points_in_polygon
from cosim.navigation.grid_sensors import (
    CAMERA_CODES, INHERENT_THRESHOLDS_M, OBSTACLE_CODES, VEHICLE_CODE, CameraDetection, GridSampler, LidarReturns,
    inherent_collision, moving_collision)
from cosim.navigation.suite import SensorReadings, SensorSuite, kidnap_pose, seed_light_colour

__all__ = [
    "BreakupZones", "CAMERA_CODES", "CameraDetection", "CarGeometry", "Estimator", "EstimatorError", "FILTERS",
    "FastEKF", "FilterpyEKF", "FilterpyUKF", "GpsFix", "GpsReceiver", "GridSampler", "INHERENT_THRESHOLDS_M",
    "LidarReturns", "OBSTACLE_CODES", "PathProgress", "SensorReadings", "SensorSuite", "VEHICLE_CODE",
    "body_points", "camera_points", "energy_speed_cap_mps", "inherent_collision", "kidnap_pose", "lidar_points",
    "make_estimator", "moving_collision", "points_in_polygon", "seed_light_colour",
]
