"""Sensor models: grid camera / lidar / proximity / inherent collision, GPS breakups and rate, odometry, seeding."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.navigation import (
    INHERENT_THRESHOLDS_M, CarGeometry, GridSampler, SensorSuite, camera_points, inherent_collision, kidnap_pose,
    lidar_points, moving_collision, points_in_polygon, seed_light_colour)
from cosim.scenario import scenario_from_dict
from cosim.world.codes import Code
from cosim.world.grid import OccupancyGrid, Zone
from cosim.world.state import ReferencePath, TrafficSnapshot, VehicleState

CAR = CarGeometry()
FRONT = CAR.front_offset_m          # 2.766 m


def scenario(**sections):
    return scenario_from_dict({k: v for k, v in sections.items()})


def road_grid(res=0.1, half_size_m=40.0) -> OccupancyGrid:
    n = int(round(2 * half_size_m / res))
    return OccupancyGrid(codes=np.ones((n, n), np.uint8), resolution_m=res, origin_xy_m=(-half_size_m, half_size_m),
                         zone_index=np.zeros((n, n), np.uint16))


def paint_box(grid, pose, code, x_range, y_range, zone=None):
    """Set ``code`` on cells whose centres lie in a car-frame box [x0, x1] x [y0, y1] at ``pose``."""
    x, y, th = pose
    rows, cols = np.indices(grid.shape)
    w = grid.cell_to_world(np.stack([rows, cols], axis=-1))
    dx, dy = w[..., 0] - x, w[..., 1] - y
    cx = math.cos(th) * dx + math.sin(th) * dy
    cy = -math.sin(th) * dx + math.cos(th) * dy
    m = (cx >= x_range[0]) & (cx <= x_range[1]) & (cy >= y_range[0]) & (cy <= y_range[1])
    grid.codes[m] = code
    if zone is not None:
        grid.zone_index[m] = zone.index
        grid.zones.append(zone)
    return m


def measure_once(grid, sc, pose=(0.0, 0.0, 0.0), v=1.0, snapshot=None, path=None):
    suite = SensorSuite(grid, sc, path)
    return suite.measure(0, VehicleState(*pose, v=v, energy_J=1e6), snapshot or TrafficSnapshot())


POSES = [(0.0, 0.0, 0.0), (1.3, -2.1, math.radians(37.0)), (-3.0, 4.0, math.radians(-150.0))]


@pytest.mark.parametrize("range_m", [3.0, 30.0])
@pytest.mark.parametrize("pose", POSES)
def test_camera_crosswalk_inside_range_but_not_beyond_nor_aside_nor_behind(range_m, pose):
    sc = scenario(sensors={"camera": {"range_m": range_m}})
    half = sc.sensors.camera.width_m / 2
    spacing = sc.sensors.camera.spacing_m

    def sees(x_range, y_range=(-half, half)):
        g = road_grid()
        paint_box(g, pose, Code.CROSSWALK, (FRONT + x_range[0], FRONT + x_range[1]), y_range)
        return measure_once(g, sc, pose)

    r = sees((range_m - 0.3, range_m + 2.0))                       # just inside its forward range
    assert r.flags.crosswalk
    assert r.flags.crosswalk_distance_m == pytest.approx(range_m - 0.3, abs=spacing + 0.1)
    assert [d.code for d in r.camera] == [Code.CROSSWALK]
    assert not sees((range_m + 0.3, range_m + 2.0)).flags.crosswalk   # just beyond it
    assert not sees((0.0, range_m), (half + 0.3, half + 2.0)).flags.crosswalk     # beyond its half-width (left)
    assert not sees((0.0, range_m), (-half - 2.0, -half - 0.3)).flags.crosswalk   # and right
    assert sees((0.0, range_m), (half - 0.3, half + 2.0)).flags.crosswalk         # just inside the half-width
    g = road_grid()
    paint_box(g, pose, Code.CROSSWALK, (-8.0, -CAR.rear_overhang_m - 0.2), (-half, half))   # behind the car
    assert not measure_once(g, sc, pose).flags.crosswalk


def test_camera_footprint_seed_default():
    pts = camera_points(scenario().sensors.camera, CAR)
    assert pts[:, 0].min() == pytest.approx(FRONT) and pts[:, 0].max() == pytest.approx(FRONT + 3.0)
    assert pts[:, 1].min() == pytest.approx(-4.0) and pts[:, 1].max() == pytest.approx(4.0)
    assert np.diff(np.unique(pts[:, 0])).max() <= 0.1763 + 1e-12
    assert len(pts) == 19 * 47          # 18 steps of 0.1667 m from the front (the seed: 17 rows from 0.176 m) x 47


def test_lidar_footprint_is_the_seed_trapezoid():
    sc = scenario()
    pts = lidar_points(sc.sensors.lidar, CAR, 0.05)
    rel = pts[1:] - (FRONT, 0.0)
    assert np.allclose(pts[0], (FRONT, 0.0))
    assert rel[:, 0].min() == pytest.approx(0.25) and rel[:, 0].max() == pytest.approx(2.75)
    near = rel[np.isclose(rel[:, 0], 0.25)]
    far = rel[np.isclose(rel[:, 0], 2.75)]
    assert np.abs(near[:, 1]).max() == pytest.approx(0.4) and np.abs(far[:, 1]).max() == pytest.approx(2.4)


@pytest.mark.parametrize("pose", POSES)
@pytest.mark.parametrize("res", [0.1, 0.2])
def test_lidar_distance_within_one_cell(pose, res):
    sc = scenario()
    for wall_m in (0.6, 1.5, 2.4):
        g = road_grid(res=res)
        paint_box(g, pose, Code.OFF_ROAD, (FRONT + wall_m, FRONT + 10.0), (-10.0, 10.0))
        r = measure_once(g, sc, pose)
        assert r.flags.obstacle_distance_m == pytest.approx(wall_m, abs=res)
        assert r.lidar.nearest_m(Code.OFF_ROAD) == pytest.approx(wall_m, abs=res)
    g = road_grid(res=res)
    paint_box(g, pose, Code.OFF_ROAD, (FRONT + 3.2, FRONT + 10.0), (-10.0, 10.0))      # beyond 2.75 m
    assert math.isinf(measure_once(g, sc, pose).flags.obstacle_distance_m)


def test_lidar_sees_persons_and_vehicles_from_the_snapshot():
    g = road_grid()
    x, y = FRONT + 1.8, 0.2
    snap = TrafficSnapshot(persons_xy=np.array([[x, y]]), person_ids=("p",))
    r = measure_once(g, scenario(), snapshot=snap)
    # a person is painted as a 0.3 m disc: the nearest return is its edge
    assert r.lidar.nearest_m(Code.PERSON) == pytest.approx(math.hypot(1.8, 0.2) - 0.3, abs=0.1)
    assert r.flags.person and r.flags.person_distance_m == pytest.approx(1.5, abs=0.2)
    box = np.array([[[FRONT + 2.0, -1.0], [FRONT + 6.0, -1.0], [FRONT + 6.0, 1.0], [FRONT + 2.0, 1.0]],
                    [[-1.0, -0.7], [2.7, -0.7], [2.7, 0.7], [-1.0, 0.7]]])      # the second one is the ego itself
    snap = TrafficSnapshot(vehicle_ids=("car1", "ego"), vehicle_footprints=box)
    r = measure_once(g, scenario(), snapshot=snap)
    assert r.lidar.nearest_m(8) == pytest.approx(2.0, abs=0.1)
    assert not r.flags.proximity_collision                                   # the ego's own footprint is ignored


def test_person_flag_only_in_the_corridor_ahead():
    g = road_grid()
    aside = TrafficSnapshot(persons_xy=np.array([[FRONT + 2.0, 3.5]]))
    r = measure_once(g, scenario(), snapshot=aside)
    assert any(d.code == Code.PERSON for d in r.camera)                       # seen ...
    assert not r.flags.person                                                 # ... but not in the way
    ahead = TrafficSnapshot(persons_xy=np.array([[FRONT + 2.0, 1.0]]))
    assert measure_once(g, scenario(), snapshot=ahead).flags.person


def test_one_contact_counts_one_collision():
    g = road_grid()
    g.codes[:, g.world_to_cell([[10.0, 0.0]])[0, 1]:] = Code.OFF_ROAD   # a wall at x = 10 m
    sc = scenario()
    suite = SensorSuite(g, sc)
    snap = TrafficSnapshot()
    counts, contacts = [], []
    # approach, touch for several ticks, back off, touch again
    xs = list(np.arange(0.0, 7.5, 0.5)) + [7.2, 7.2, 7.2, 7.2, 5.0, 4.0, 7.3, 7.3, 7.3]
    for k, x in enumerate(xs):
        r = suite.measure(k, VehicleState(x, 0.0, 0.0, v=0.5, energy_J=1e6), snap)
        counts.append(r.collisions)
        contacts.append(r.flags.proximity_collision)
    assert counts[-1] == 2
    first = contacts.index(True)
    # front at x + 2.766 + 0.1 threshold reaches the wall cell edge (9.95 m) from x = 7.1 m
    assert xs[first] == pytest.approx(7.5, abs=0.5) and xs[first] >= 7.0
    assert max(r for r in counts[: contacts.index(False, first)]) == 1
    assert suite.contact_ticks == 3


def test_inherent_collision_prediction():
    assert np.allclose(INHERENT_THRESHOLDS_M, [0.957, 0.945, 0.930, 0.911, 0.886, 0.850, 0.797, 0.709, 0.532, 0.0],
                       atol=5e-4)
    ahead = np.array([[1.5, 0.0]])
    assert inherent_collision(ahead, 2.0, 0.1)           # 1.5 m ahead at 2 m/s: within 0.85 m at step 6
    assert not inherent_collision(ahead, 0.3, 0.1)       # slow: still 1.23 m away after 0.9 s
    assert not inherent_collision(np.array([[1.5, 1.2]]), 5.0, 0.1)   # beside the path
    assert inherent_collision(np.array([[0.9, 0.0]]), 0.0, 0.1)      # already within the first threshold
    g = road_grid()
    paint_box(g, (0, 0, 0), Code.OFF_ROAD, (FRONT + 1.5, FRONT + 1.7), (-0.2, 0.2))
    assert measure_once(g, scenario(), v=2.0).flags.inherent_collision
    assert not measure_once(g, scenario(), v=0.2).flags.inherent_collision


def _light_grid():
    g = road_grid()
    paint_box(g, (0, 0, 0), Code.TRAFFIC_LIGHT, (FRONT + 1.0, FRONT + 1.5), (-2.0, 2.0),
              Zone(index=1, code=Code.TRAFFIC_LIGHT, name="L1", tls_id="J1", link_index=0))
    paint_box(g, (0, 0, 0), Code.TRAFFIC_LIGHT, (FRONT + 1.0, FRONT + 1.5), (2.5, 3.9),
              Zone(index=2, code=Code.TRAFFIC_LIGHT, name="L2"))
    return g


def test_red_light_colour_from_the_snapshot_by_zone():
    g = _light_grid()
    r = measure_once(g, scenario(), snapshot=TrafficSnapshot(light_states={1: "r", 2: "g"}))
    assert r.flags.red_light and r.flags.red_light_distance_m == pytest.approx(1.0, abs=0.2)
    lights = {d.zone_index: d.light for d in r.camera}
    assert lights == {1: "r", 2: "g"}
    assert not measure_once(g, scenario(), snapshot=TrafficSnapshot(light_states={1: "g", 2: "g"})).flags.red_light
    assert measure_once(g, scenario(), snapshot=TrafficSnapshot(light_states={1: "y", 2: "g"})).flags.red_light
    # zone 2 red, but the path does not pass through it: no flag
    path = ReferencePath(xy=np.c_[np.linspace(0, 10, 201), np.zeros(201)], heading=np.zeros(201),
                         curvature=np.zeros(201), s_m=np.linspace(0, 10, 201))
    snap = TrafficSnapshot(light_states={1: "g", 2: "r"})
    assert measure_once(g, scenario(), snapshot=snap).flags.red_light
    assert not measure_once(g, scenario(), snapshot=snap, path=path).flags.red_light


def test_light_without_sumo_uses_the_seed_cycle():
    assert [seed_light_colour(k) for k in (0, 98, 99, 198, 199)] == ["r", "r", "g", "g", "r"]
    g = _light_grid()
    suite = SensorSuite(g, scenario())
    st = VehicleState(0, 0, 0, v=0.0, energy_J=1e6)
    assert suite.measure(0, st, TrafficSnapshot()).flags.red_light
    assert not suite.measure(120, st, TrafficSnapshot()).flags.red_light


def test_stop_sign_and_speed_limit_zones():
    g = road_grid()
    paint_box(g, (0, 0, 0), Code.STOP_SIGN, (FRONT + 2.0, FRONT + 2.4), (-2, 2), Zone(1, Code.STOP_SIGN))
    paint_box(g, (0, 0, 0), Code.SPEED_LIMIT, (FRONT + 1.0, FRONT + 1.5), (-4, -1), Zone(2, Code.SPEED_LIMIT,
                                                                                           speed_limit_kmh=15.0))
    r = measure_once(g, scenario())
    assert r.flags.stop_sign and r.flags.stop_sign_distance_m == pytest.approx(2.0, abs=0.2)
    assert r.flags.speed_limit and r.flags.speed_limit_mps == pytest.approx(15 / 3.6)
    assert r.flags.speed_limit_distance_m == pytest.approx(1.0, abs=0.2)
    g = road_grid()
    paint_box(g, (0, 0, 0), Code.SPEED_LIMIT, (-5.0, 1.0), (-4, 4), Zone(3, Code.SPEED_LIMIT))   # under the car
    r = measure_once(g, scenario(events={"speed_limit_kmh": 12.0}))
    assert r.flags.speed_limit and r.flags.speed_limit_mps == pytest.approx(12 / 3.6)
    assert r.flags.speed_limit_distance_m == 0.0


def test_gps_breakup_zone_code6_and_scenario_polygon():
    g = road_grid()
    paint_box(g, (0, 0, 0), Code.GPS_BREAKUP, (-1.0, 1.0), (-1.0, 1.0))
    r = measure_once(g, scenario())
    assert r.gps_xy is None and r.flags.gps_lost
    sc = scenario(events={"gps_breakup_zones": [[(5, -1), (7, -1), (7, 1), (5, 1)]]})
    suite = SensorSuite(road_grid(), sc)
    got = [suite.measure(k, VehicleState(x, 0.0, 0.0, v=1.0, energy_J=1e6), TrafficSnapshot())
           for k, x in enumerate([4.0, 5.5, 6.9, 7.5])]
    assert [r.gps_xy is None for r in got] == [False, True, True, False]
    assert [r.flags.gps_lost for r in got] == [False, True, True, False]
    assert points_in_polygon([[6, 0], [8, 0]], np.array([(5, -1), (7, -1), (7, 1), (5, 1)])).tolist() == [True, False]


def test_random_breakups_probability_and_duration():
    sc = scenario(events={"random_breakup_probability": 0.01, "random_breakup_duration_s": 2.0},
                  simulation={"seed": 9})
    suite = SensorSuite(road_grid(), sc)
    lost = np.array([suite.measure(k, VehicleState(0.0, 0.0, 0.0, energy_J=1e6), TrafficSnapshot()).flags.gps_lost
                     for k in range(5000)])
    starts = np.flatnonzero(np.diff(lost.astype(int)) == 1) + 1
    runs = [len(list(g)) for g in np.split(lost, np.flatnonzero(np.diff(lost.astype(int))) + 1) if g[0]]
    assert 20 <= len(starts) <= 60                         # ~ 5000 free ticks x 0.01 / (1 + 0.2)
    assert all(n % 20 == 0 for n in runs)                 # 2 s = 20 ticks each (back-to-back ones merge)


@pytest.mark.parametrize("rate", [1.0, 2.5, 10.0])
def test_gps_rate(rate):
    suite = SensorSuite(road_grid(), scenario(sensors={"gps_rate_hz": rate}))
    fixes = [suite.measure(k, VehicleState(0, 0, 0, energy_J=1.0), TrafficSnapshot()).gps_xy is not None
             for k in range(100)]
    assert sum(fixes) == int(rate * 10)


def test_gps_latency_delivers_old_fixes():
    sc = scenario(sensors={"gps_latency_s": 0.3, "gps_sigma_m": 0.0})
    suite = SensorSuite(road_grid(), sc)
    got = [suite.measure(k, VehicleState(float(k), 0.0, 0.0, v=10.0, energy_J=1.0), TrafficSnapshot())
           for k in range(6)]
    assert [r.gps_xy is None for r in got] == [True, True, True, False, False, False]
    assert got[3].gps_xy[0] == pytest.approx(0.0) and got[3].gps_time_s == pytest.approx(0.0)
    assert got[5].gps_xy[0] == pytest.approx(2.0)


def test_odometry_drift_and_visual_heading():
    sc = scenario(sensors={"visual_odometry_sigma_rad": 0.0})
    suite = SensorSuite(road_grid(), sc)
    th = math.radians(45.0)
    d = 0.3
    r0 = suite.measure(0, VehicleState(0, 0, th, v=3, energy_J=1), TrafficSnapshot())
    assert r0.odometry_increment_m == 0.0
    r1 = suite.measure(1, VehicleState(d * math.cos(th), d * math.sin(th), th + 0.02, v=3, energy_J=1),
                       TrafficSnapshot())
    eps = sc.sensors.odometry_drift_m
    expected = math.hypot(d * math.cos(th) - eps * math.sin(th + 0.02), d * math.sin(th) - eps * math.cos(th + 0.02))
    assert r1.odometry_increment_m == pytest.approx(expected)
    assert r1.visual_heading_increment_rad == pytest.approx(0.02)
    # stopped: the wheels do not turn, no drift
    r2 = suite.measure(2, VehicleState(d * math.cos(th), d * math.sin(th), th + 0.02, v=0, energy_J=1),
                       TrafficSnapshot())
    assert r2.odometry_increment_m == 0.0
    # reversing counts negative
    r_back = suite.measure(3, VehicleState(0.0, 0.0, th + 0.02, v=0, energy_J=1), TrafficSnapshot())
    assert r_back.odometry_increment_m < -0.25
    # a kidnap: the true pose jumps; odometry does not see it
    r3 = suite.measure(4, VehicleState(20.0, 5.0, 1.0, v=0, energy_J=1), TrafficSnapshot())
    assert r3.teleported and r3.odometry_increment_m == 0.0 and r3.visual_heading_increment_rad == 0.0


def test_kidnap_pose_from_the_scenario():
    sc = scenario(events={"kidnap": [{"time_s": 12.0, "to": (3.0, 4.0), "heading_deg": 90.0}]})
    assert kidnap_pose(sc, 119) is None
    assert kidnap_pose(sc, 120) == pytest.approx((3.0, 4.0, math.pi / 2))


def _readings(sc, ticks=50):
    g = road_grid(res=0.2, half_size_m=20.0)
    paint_box(g, (0, 0, 0), Code.CROSSWALK, (FRONT + 4.0, FRONT + 5.0), (-3, 3))
    suite = SensorSuite(g, sc)
    out = []
    for k in range(ticks):
        r = suite.measure(k, VehicleState(0.1 * k, 0.0, 0.01 * k, v=1.0, energy_J=1e6), TrafficSnapshot())
        out.append((None if r.gps_xy is None else tuple(r.gps_xy), r.compass_rad, r.odometry_increment_m,
                    r.visual_heading_increment_rad, r.flags.crosswalk, r.flags.crosswalk_distance_m))
    return out


def test_same_seed_same_readings_and_independent_streams():
    base = {"simulation": {"seed": 42}, "events": {"random_breakup_probability": 0.05}}
    a, b = _readings(scenario(**base)), _readings(scenario(**base))
    assert a == b
    assert any(r[4] for r in a)
    other = _readings(scenario(simulation={"seed": 43}, events={"random_breakup_probability": 0.05}))
    assert [r[0] for r in other] != [r[0] for r in a]
    # changing one sensor's noise leaves every other sensor's draws unchanged
    louder = _readings(scenario(sensors={"compass_sigma_rad": 0.2}, **base))
    assert [r[0] for r in louder] == [r[0] for r in a] and [r[3] for r in louder] == [r[3] for r in a]
    assert [r[1] for r in louder] != [r[1] for r in a]


def test_sampler_matches_grid_lookup():
    """The vectorised gather reads exactly what OccupancyGrid.lookup reads at the same world points."""
    rng = np.random.default_rng(0)
    g = OccupancyGrid(codes=rng.integers(0, 8, (80, 120)).astype(np.uint8), resolution_m=0.25,
                      origin_xy_m=(10.0, -5.0))
    pts = rng.uniform(-6, 6, (500, 2))
    s = GridSampler(g, {"a": pts})
    for x, y, th in [(20.0, -12.0, 0.3), (11.0, -6.0, -2.5), (0.0, 0.0, 1.0)]:
        codes, _ = s.sample(x, y, th)
        assert np.array_equal(codes, g.lookup(s.world_points("a", x, y, th)))


@pytest.mark.parametrize("range_m", [3.0, 30.0])
def test_flag_distances_use_the_camera_range_that_is_set(range_m):
    """A light zone 25 m ahead: seen with its distance by a 30 m camera, not by the seed's 3 m one."""
    g = road_grid()
    paint_box(g, (0, 0, 0), Code.TRAFFIC_LIGHT, (FRONT + 25.0, FRONT + 25.5), (-2.0, 2.0),
              Zone(index=1, code=Code.TRAFFIC_LIGHT))
    r = measure_once(g, scenario(sensors={"camera": {"range_m": range_m}}),
                     snapshot=TrafficSnapshot(light_states={1: "r"}))
    if range_m < 25.0:
        assert not r.flags.red_light and math.isinf(r.flags.red_light_distance_m)
    else:
        assert r.flags.red_light and r.flags.red_light_distance_m == pytest.approx(25.0, abs=0.2)


def test_walking_person_on_a_collision_course():
    """A person 4 m ahead and 3 m to the side walking into the lane: predicted; walking away: not."""
    g = road_grid()
    sc = scenario()
    into = TrafficSnapshot(persons_xy=np.array([[FRONT + 2.5, 2.4]]), persons_heading=np.array([-math.pi / 2]),
                           persons_speed=np.array([3.0]))
    away = TrafficSnapshot(persons_xy=np.array([[FRONT + 2.5, 2.4]]), persons_heading=np.array([math.pi / 2]),
                           persons_speed=np.array([3.0]))
    assert measure_once(g, sc, v=3.0, snapshot=into).flags.inherent_collision
    assert not measure_once(g, sc, v=3.0, snapshot=away).flags.inherent_collision
    assert moving_collision(np.array([[2.0, 0.0]]), np.array([[-3.0, 0.0]]), 0.0, 0.1)      # coming head-on
    assert not moving_collision(np.array([[4.0, 0.0]]), np.array([[-3.0, 0.0]]), 0.0, 0.1)  # beyond the 1 s horizon
    assert not moving_collision(np.array([[3.0, 0.0]]), np.array([[3.0, 0.0]]), 1.0, 0.1)   # walking ahead, faster
