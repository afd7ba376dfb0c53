"""Navigation: sensor models, state estimation (EKF/UKF), grid sensors, energy speed cap. Pure; imports only world.

    suite = SensorSuite(grid, scenario, path)          # seeded from scenario.simulation.seed
    readings = suite.measure(tick, true_state, snapshot)
    est = make_estimator(scenario, initial_pose=(x, y, theta))
    estimate = est.step(readings)
"""

import importlib

#: where each public name lives: a module is imported when one of its names is first asked for, so the
#: sensors node does not load the estimator's scipy/filterpy nor the navigation node the sensors' numba
_HOME = {
    "PathProgress": "energy", "energy_speed_cap_mps": "energy",
    "FILTERS": "estimator", "Estimator": "estimator", "EstimatorError": "estimator", "make_estimator": "estimator",
    "FastEKF": "filters", "FilterpyEKF": "filterpy_cores", "FilterpyUKF": "filterpy_cores",
    "CarGeometry": "footprints", "body_points": "footprints", "camera_points": "footprints",
    "lidar_points": "footprints",
    "BreakupZones": "gps", "GpsFix": "gps", "GpsReceiver": "gps", "points_in_polygon": "gps",
    "CAMERA_CODES": "grid_sensors", "INHERENT_THRESHOLDS_M": "grid_sensors", "OBSTACLE_CODES": "grid_sensors",
    "VEHICLE_CODE": "grid_sensors", "CameraDetection": "readings", "GridSampler": "grid_sensors",
    "LidarReturns": "readings", "inherent_collision": "grid_sensors", "moving_collision": "grid_sensors",
    "SensorReadings": "readings", "SensorSuite": "suite", "kidnap_pose": "suite", "seed_light_colour": "suite",
}


def __getattr__(name: str):
    if name in _HOME:
        value = getattr(importlib.import_module(f"cosim.navigation.{_HOME[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'cosim.navigation' has no attribute {name!r}")


__all__ = [
    "BreakupZones", "CAMERA_CODES", "CameraDetection", "CarGeometry", "Estimator", "EstimatorError", "FILTERS",
    "FastEKF", "FilterpyEKF", "FilterpyUKF", "GpsFix", "GpsReceiver", "GridSampler", "INHERENT_THRESHOLDS_M",
    "LidarReturns", "OBSTACLE_CODES", "PathProgress", "SensorReadings", "SensorSuite", "VEHICLE_CODE",
    "body_points", "camera_points", "energy_speed_cap_mps", "inherent_collision", "kidnap_pose", "lidar_points",
    "make_estimator", "moving_collision", "points_in_polygon", "seed_light_colour",
]
