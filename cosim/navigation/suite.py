"""The sensor suite: every sensor of the car, read once per tick from the true state and the traffic snapshot.

Randomness: one numpy Generator per noisy sensor, spawned from
``SeedSequence([scenario.simulation.seed, NAVIGATION_STREAM])`` in a fixed
order, so the same seed gives the same readings and adding a sensor later
does not shift the others' streams.

Departures from the seed (N1-N8, W, X), on purpose:
- flags hold for the tick they are seen (the seed kept red light, inherent
  collision and the speed-limit popup until overwritten); a person in view
  no longer hides the speed-limit check; timing (stop-sign wait) is control's;
- camera, lidar and proximity footprints come from the scenario and cover
  their region exactly on any grid; distances are measured, not only flags;
- lights, stop signs, crosswalks and speed zones raise flags only when the
  reference path passes through their zone (a wide camera also sees the
  crossing road's light); persons only within the car's corridor;
- the proximity box is the body (width 1.508 m), filled, not the 1.28 m
  outline; collision prediction also counts persons and other vehicles
  seen by the lidar, and walking persons with their own velocity;
- GPS breakups: the map's code-6 cells and zones, scenario polygons, and
  random ones with the scenario's probability and duration (the seed: fixed
  0.001, the first one 10 steps, the bounds test with swapped axes);
- wheel odometry reads nothing while the car stands or is moved bodily
  (kidnap): the seed's drift is added only to real motion;
- other vehicles (not in the seed): every one whose footprint lies in the
  corridor of the reference path ahead is reported with its distance along
  the path and its speed along it, nearest first, for car following (the lidar's
  nearest return also sees the road's edges in curves, so it cannot say
  whether a car is in the way).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numba import njit

from cosim.navigation.footprints import CarGeometry, body_points, camera_points, lidar_points
from cosim.navigation.gps import BreakupZones, GpsReceiver
from cosim.navigation.readings import SensorReadings
from cosim.navigation.grid_sensors import (
    VEHICLE_CODE, CameraDetection, GridSampler, LidarReturns, any_contact, camera_detections,
    inherent_collision, lidar_returns, moving_collision)
from cosim.scenario import Scenario
from cosim.world.codes import Code
from cosim.world.dynamic import PERSON_RADIUS_M, paint_dynamic_layer
from cosim.world.grid import OccupancyGrid
from cosim.world.state import EventFlags, ReferencePath, TrafficSnapshot, VehicleState, wrap_angle

#: Tags the navigation streams so they differ from other parts' streams drawn from the same seed.
NAVIGATION_STREAM = 0x4E4156  # "NAV"
#: Stream order (append only).
STREAMS = ("gps_noise", "gps_breakup", "compass", "visual_odometry")
#: Persons closer than this to the car's front are checked for a collision course (10 steps at <= 10 m/s closing).
PERSON_PREDICTION_RADIUS_M = 12.0
#: Light letters that mean "stop" (SUMO: red, red-yellow, amber).
STOP_LIGHTS = frozenset("ryu")
#: Seed W1 cycle for a light zone SUMO does not drive: 99 ticks red, then 100 green.
SEED_LIGHT_RED_TICKS, SEED_LIGHT_PERIOD_TICKS = 99, 199
#: a vehicle ahead is looked for from this far behind the car's reference point (points there are not ahead)
VEHICLE_WINDOW_BACK_M = 3.0
#: on a new path the car is looked for in its first stretch this long (plus what it can have driven since)
PATH_LOCATE_M = 20.0
#: spacing of the coarse look at the path that picks the footprints worth a close one
COARSE_STEP_M = 0.5
_PERSON, _CROSSWALK, _LIGHT, _STOP, _LIMIT = (int(c) for c in (Code.PERSON, Code.CROSSWALK, Code.TRAFFIC_LIGHT,
                                                                 Code.STOP_SIGN, Code.SPEED_LIMIT))


def seed_light_colour(tick: int) -> str:
    """The seed's one-counter light cycle (starts red), for light zones without a SUMO light."""
    return "r" if tick % SEED_LIGHT_PERIOD_TICKS < SEED_LIGHT_RED_TICKS else "g"


def objects_near(snapshot: TrafficSnapshot, window: OccupancyGrid, margin_cells: float = 2.0) -> TrafficSnapshot:
    """The persons and vehicle footprints that can touch ``window`` (for painting only; the rest are far away).

    Painting the others draws nothing in the window: a person's disc or a
    footprint whose bounding box lies wholly outside it (with a margin for
    rounding) adds no cell, and cv2.fillPoly's scanline parity inside the
    window is unchanged without a polygon lying wholly to one side. The
    sensors see the same layer, at a cost that no longer grows with every
    object on the map.
    """
    res = window.resolution_m
    ox, oy = window.origin_xy_m
    h, w = window.shape
    margin = margin_cells * res
    x0, x1 = ox - margin, ox + (w - 1) * res + margin
    y0, y1 = oy - (h - 1) * res - margin, oy + margin
    persons = snapshot.persons_xy
    if len(persons):
        r = PERSON_RADIUS_M
        px, py = persons[:, 0], persons[:, 1]
        persons = persons[(px >= x0 - r) & (px <= x1 + r) & (py >= y0 - r) & (py <= y1 + r)]
    feet = snapshot.vehicle_footprints
    if len(feet):
        fx, fy = feet[..., 0], feet[..., 1]
        feet = feet[(fx.max(axis=1) >= x0) & (fx.min(axis=1) <= x1) & (fy.max(axis=1) >= y0) & (fy.min(axis=1) <= y1)]
    return TrafficSnapshot(persons_xy=persons, vehicle_footprints=feet)


def vehicles_ahead(path_xy: np.ndarray, path_s_m: np.ndarray, path_heading: np.ndarray, k_car: int,
                   front_offset_m: float, footprints: np.ndarray, speeds_mps: np.ndarray, range_m: float,
                   half_width_m: float) -> tuple[tuple[float, float], ...]:
    """Every other vehicle in the corridor of the path ahead: ((distance from the car's front, speed along the path), ...).

    Nearest first (ties: the footprint listed first). The path samples from VEHICLE_WINDOW_BACK_M behind
    sample ``k_car`` (the car's reference point) to ``range_m`` beyond the front make the corridor's centre
    line; a footprint (corners (V, 4, 2)) is in it when a point of its outline (edges sampled finer than
    ``half_width_m``) lies within ``half_width_m`` of a sample at or ahead of the car. A vehicle's distance
    is the arc length of its nearest such point minus the front's (0 when it overlaps the front or passes
    alongside), accurate to a path sample; its speed is projected on the path's heading there (< 0 when
    it comes towards the car). Every one is reported, not only the nearest: a fast one passing alongside
    (distance 0) must not hide a standing one just beyond it. () when none.
    """
    n = len(path_s_m)
    if not len(footprints) or n == 0:
        return ()
    s_car = float(path_s_m[k_car])
    lo = int(np.searchsorted(path_s_m, s_car - VEHICLE_WINDOW_BACK_M))
    hi = min(n, int(np.searchsorted(path_s_m, s_car + front_offset_m + range_m, side="right")) + 1)
    span_m = float(path_s_m[hi - 1] - path_s_m[lo])
    step = max(1, int((hi - lo) * COARSE_STEP_M / max(span_m, 1e-9)))
    feet = np.ascontiguousarray(footprints, dtype=np.float64)
    best_j = _nearest_in_corridor(np.ascontiguousarray(path_xy[lo:hi], dtype=np.float64), lo == 0, hi == n,
                                  np.ascontiguousarray(path_s_m[lo:hi], dtype=np.float64), s_car, feet,
                                  float(half_width_m), step, COARSE_STEP_M)
    found = np.flatnonzero(best_j >= 0)
    if not len(found):
        return ()
    order = found[np.argsort(path_s_m[lo + best_j[found]], kind="stable")]
    with_speeds = len(speeds_mps) == len(footprints)
    out = []
    for v in order:
        j = lo + int(best_j[v])
        distance = max(float(path_s_m[j]) - s_car - front_offset_m, 0.0)
        fwd = feet[v, 0] - feet[v, 3]                                    # rear-left -> front-left
        speed = float(speeds_mps[v]) if with_speeds else 0.0
        heading = math.atan2(float(fwd[1]), float(fwd[0]))
        out.append((distance, speed * math.cos(heading - float(path_heading[j]))))
    return tuple(out)


def vehicle_ahead(path_xy: np.ndarray, path_s_m: np.ndarray, path_heading: np.ndarray, k_car: int,
                  front_offset_m: float, footprints: np.ndarray, speeds_mps: np.ndarray, range_m: float,
                  half_width_m: float) -> tuple[float, float]:
    """The nearest of :func:`vehicles_ahead`: (distance from the car's front, speed along the path); (inf, 0.0) when none."""
    found = vehicles_ahead(path_xy, path_s_m, path_heading, k_car, front_offset_m, footprints, speeds_mps,
                           range_m, half_width_m)
    return found[0] if found else (math.inf, 0.0)


@njit(cache=True)
def _nearest_in_corridor(win, first_is_start, last_is_end, win_s, s_car, feet, r, step, coarse_m):
    """Per footprint, the window sample of its outline point nearest along the path within r of it (-1: none).

    Only footprints whose bounding box meets the window's and whose centre comes within reach of a
    coarse sample (every ``step``) are sampled; each outline point's nearest sample is searched among
    the coarse ones, then among the fine ones within a coarse step of it. A point nearest the window's
    first or last sample may lie beyond it (behind the car, beyond the range) and does not count.
    """
    w = win.shape[0]
    x0, x1, y0, y1 = win[0, 0], win[0, 0], win[0, 1], win[0, 1]
    for k in range(w):
        x0, x1 = min(x0, win[k, 0]), max(x1, win[k, 0])
        y0, y1 = min(y0, win[k, 1]), max(y1, win[k, 1])
    r2 = r * r
    best = np.full(feet.shape[0], -1, np.int64)
    for v in range(feet.shape[0]):
        best_s = math.inf
        fx0, fx1 = feet[v, :, 0].min(), feet[v, :, 0].max()
        fy0, fy1 = feet[v, :, 1].min(), feet[v, :, 1].max()
        if fx1 < x0 - r or fx0 > x1 + r or fy1 < y0 - r or fy0 > y1 + r:
            continue
        cx, cy = feet[v, :, 0].mean(), feet[v, :, 1].mean()
        reach = 0.0
        for c in range(4):
            reach = max(reach, math.hypot(feet[v, c, 0] - cx, feet[v, c, 1] - cy))
        gap2 = math.inf
        for k in range(0, w, step):
            gap2 = min(gap2, (win[k, 0] - cx) ** 2 + (win[k, 1] - cy) ** 2)
        if gap2 > (reach + r + coarse_m) ** 2:
            continue
        for e in range(4):
            ax, ay = feet[v, e, 0], feet[v, e, 1]
            ex, ey = feet[v, (e + 1) % 4, 0] - ax, feet[v, (e + 1) % 4, 1] - ay
            m = max(1, int(math.ceil(math.hypot(ex, ey) / max(r, 1e-3))))
            for q in range(m):
                px, py = ax + ex * q / m, ay + ey * q / m
                jc, dc = 0, math.inf
                for k in range(0, w, step):
                    d2 = (win[k, 0] - px) ** 2 + (win[k, 1] - py) ** 2
                    if d2 < dc:
                        jc, dc = k, d2
                j, dj = jc, math.inf
                for k in range(max(0, jc - step), min(w, jc + step + 1)):
                    d2 = (win[k, 0] - px) ** 2 + (win[k, 1] - py) ** 2
                    if d2 < dj:
                        j, dj = k, d2
                if dj > r2 or win_s[j] < s_car or win_s[j] >= best_s:
                    continue
                if (j == 0 and not first_is_start) or (j == w - 1 and not last_is_end):
                    continue
                best[v], best_s = j, win_s[j]
    return best


def kidnap_pose(scenario: Scenario, tick: int) -> tuple[float, float, float] | None:
    """The pose a scenario's kidnap event moves the car to at this tick (the master applies it), else None."""
    dt = scenario.simulation.dt_s
    for ev in scenario.events.kidnap:
        if int(round(ev.time_s / dt)) == tick:
            return float(ev.to[0]), float(ev.to[1]), float(wrap_angle(ev.heading_rad))
    return None


def contact_party(body_codes: np.ndarray, body_pts_car: np.ndarray, x: float, y: float, theta: float,
                  snap: TrafficSnapshot) -> tuple[str, str]:
    """(kind, SUMO id) of what the grown body touches: a vehicle first, then a person, else the road edge.

    The other party is the vehicle (footprint centre) or person nearest the body samples on its code.
    """
    c, s = math.cos(theta), math.sin(theta)
    for code, kind in ((VEHICLE_CODE, "vehicle"), (_PERSON, "person")):
        hit = body_codes == code
        if not hit.any():
            continue
        p = body_pts_car[hit]
        world = np.stack([x + c * p[:, 0] - s * p[:, 1], y + s * p[:, 0] + c * p[:, 1]], axis=1)
        if kind == "vehicle" and len(snap.vehicle_footprints):
            centres, ids = snap.vehicle_footprints.mean(axis=1), snap.vehicle_ids
        elif kind == "person" and len(snap.persons_xy):
            centres, ids = snap.persons_xy, snap.person_ids
        else:
            return kind, ""
        d = np.hypot(centres[:, None, 0] - world[None, :, 0], centres[:, None, 1] - world[None, :, 1]).min(axis=1)
        i = int(np.argmin(d))
        return kind, str(ids[i]) if i < len(ids) else ""
    return "road_edge", ""


class SensorSuite:
    """GPS, compass, odometry, visual odometry, camera, lidar, proximity and collision prediction."""

    def __init__(self, grid: OccupancyGrid, scenario: Scenario, path: ReferencePath | None = None,
                 ego_vehicle_id: str = "ego"):
        sc, s = scenario, scenario.sensors
        self.grid = grid
        self.scenario = scenario
        self.dt_s = sc.simulation.dt_s
        self.car = CarGeometry.from_vehicle(sc.vehicle)
        self.ego_vehicle_id = ego_vehicle_id
        fine = grid.resolution_m / math.sqrt(2.0) * 0.99   # a rotated lattice this fine touches every cell
        self.sampler = GridSampler(grid, {
            "camera": camera_points(s.camera, self.car),
            "lidar": lidar_points(s.lidar, self.car, s.lidar.spacing_m or fine),
            "body": body_points(self.car, sc.vehicle.collision_threshold_m, fine),
        })
        sl = self.sampler.slices
        self._cam, self._lid, self._body = sl["camera"], sl["lidar"], sl["body"]
        pts = self.sampler.points_car
        self._cam_pts, self._lid_pts, self._body_pts = pts[self._cam], pts[self._lid], pts[self._body]
        self._person_corridor_m = 0.5 * self.car.width_m + s.camera.person_corridor_m
        self._cam_in_corridor = np.abs(self._cam_pts[:, 1]) <= self._person_corridor_m
        streams = np.random.SeedSequence([sc.simulation.seed, NAVIGATION_STREAM]).spawn(len(STREAMS))
        rng = {name: np.random.default_rng(ss) for name, ss in zip(STREAMS, streams)}
        self._compass_rng, self._vo_rng = rng["compass"], rng["visual_odometry"]
        ev = sc.events
        self.gps = GpsReceiver(s.gps_sigma_m, s.gps_rate_hz, s.gps_latency_s, self.dt_s,
                               BreakupZones(grid, ev.gps_breakup_zones), ev.random_breakup_probability,
                               ev.random_breakup_duration_s, rng["gps_noise"], rng["gps_breakup"])
        self.compass_sigma_rad = s.compass_sigma_rad
        self.vo_sigma_rad = s.visual_odometry_sigma_rad
        self.odometry_drift_m = s.odometry_drift_m
        self.max_step_m = 2.0 * sc.vehicle.max_speed_mps * self.dt_s + 0.5
        self._speed_limit_of_zone = {z.index: (z.speed_limit_kmh or ev.speed_limit_kmh) / 3.6
                                     for z in grid.zones if z.code == Code.SPEED_LIMIT}
        self._default_limit_mps = ev.speed_limit_kmh / 3.6
        self.route_zones: frozenset[int] | None = None
        self._vehicle_range_m = max(s.vehicle_range_m, s.camera.range_m)
        self._vehicle_half_width_m = 0.5 * self.car.width_m + s.vehicle_corridor_margin_m
        self._v_max_mps = sc.vehicle.max_speed_mps
        self._tick = 0
        self.set_path(path)
        self._prev: tuple[float, float, float] | None = None
        self._odo_x = self._odo_y = 0.0
        self._tick = 0
        self._light_states: dict[int, str] = {}
        self.collisions = 0
        self.contact_ticks = 0

    # ------------------------------------------------------------------ configuration
    def set_path(self, path: ReferencePath | None) -> None:
        """Zones the path passes through: lights, stop signs, crosswalks and speed zones off it raise no flag.

        The path is also the corridor in which other vehicles count as ahead; the car is at its start.
        """
        self._path = path if path is not None and len(path) else None
        if self._path is not None:
            self._path_xy = np.ascontiguousarray(path.xy, float)
            self._path_s = np.asarray(path.s_m, float)
            self._path_heading = np.asarray(path.heading, float)
        self._path_k = 0
        self._path_k_tick = self._tick
        self._path_located = False
        if path is None or not len(path) or self.grid.zone_index is None:
            self.route_zones = None
            return
        z = self.grid.zone_at(np.asarray(path.xy, float))
        self.route_zones = frozenset(int(v) for v in np.unique(z) if v)

    def _on_route(self, zone: int) -> bool:
        return zone == 0 or self.route_zones is None or zone in self.route_zones

    def _light(self, zone: int) -> str:
        colour = self._light_states.get(zone)
        return colour if colour is not None else seed_light_colour(self._tick)

    # ------------------------------------------------------------------ one tick
    def measure(self, tick: int, true_state: VehicleState, snapshot: TrafficSnapshot) -> SensorReadings:
        x, y, th = float(true_state.x), float(true_state.y), float(true_state.theta)
        self._tick = tick
        # odometry (seed C3: drift eps*(sin, cos) in its y-down frame = -eps*(sin, cos) here) and visual odometry
        teleported = False
        increment = dth_true = 0.0
        if self._prev is not None:
            dx, dy = x - self._prev[0], y - self._prev[1]
            step = math.hypot(dx, dy)
            if step > self.max_step_m:
                teleported = True
            elif step > 0.0:
                backwards = dx * math.cos(self._prev[2]) + dy * math.sin(self._prev[2]) < 0.0
                dx -= self.odometry_drift_m * math.sin(th)
                dy -= self.odometry_drift_m * math.cos(th)
                self._odo_x += dx
                self._odo_y += dy
                increment = -math.hypot(dx, dy) if backwards else math.hypot(dx, dy)
                dth_true = wrap_angle(th - self._prev[2])
        self._prev = (x, y, th)
        vo = dth_true + self.vo_sigma_rad * float(self._vo_rng.standard_normal())
        compass = wrap_angle(th + self.compass_sigma_rad * float(self._compass_rng.standard_normal()))
        fix = self.gps.step(tick, x, y)
        # grid sensors on the static grid + persons and other vehicles
        snap = snapshot
        if self.ego_vehicle_id in snapshot.vehicle_ids:
            keep = [i for i, v in enumerate(snapshot.vehicle_ids) if v != self.ego_vehicle_id]
            speed = snapshot.vehicle_speed
            snap = dataclasses.replace(snapshot, vehicle_ids=tuple(snapshot.vehicle_ids[i] for i in keep),
                                       vehicle_footprints=snapshot.vehicle_footprints[keep],
                                       vehicle_speed=speed[keep] if len(speed) == len(snapshot.vehicle_ids) else speed)
        paint = None
        if len(snap.persons_xy) or len(snap.vehicle_footprints):
            def paint(window: OccupancyGrid) -> np.ndarray:
                return paint_dynamic_layer(window, objects_near(snap, window), vehicle_code=VEHICLE_CODE)
        self._light_states = snapshot.light_states
        codes, idx, zones = self.sampler.sample_with_zones(x, y, th, paint)
        front = self.car.front_offset_m
        cam_codes = codes[self._cam]
        detections = camera_detections(cam_codes, zones[self._cam], self._cam_pts, front, self._light)
        lidar = lidar_returns(codes[self._lid], self._lid_pts, front)
        body_codes = codes[self._body]
        contact = any_contact(body_codes)
        if contact:
            if self.contact_ticks == 0:
                self.collisions += 1
            self.contact_ticks += 1
        else:
            self.contact_ticks = 0
        flags = self._flags(detections, cam_codes, lidar, body_codes, zones[self._body], true_state)
        flags.proximity_collision = contact
        kind, other = contact_party(body_codes, self._body_pts, x, y, th, snap) if contact else ("", "")
        flags.inherent_collision = (inherent_collision(lidar.points_car, float(true_state.v), self.dt_s)
                                    or self._persons_collision(snap, x, y, th, float(true_state.v)))
        flags.gps_lost = self.gps.in_breakup
        flags.link = snapshot.ego_link     # SUMO's right of way for the next link, judged by control
        if len(snap.vehicle_footprints) and self._path is not None:
            ahead = vehicles_ahead(self._path_xy, self._path_s, self._path_heading,
                                   self._path_index(x, y, teleported), self.car.front_offset_m,
                                   snap.vehicle_footprints, snap.vehicle_speed, self._vehicle_range_m,
                                   self._vehicle_half_width_m)
            if ahead:
                flags.vehicle_ahead = True
                flags.vehicle_ahead_distance_m, flags.vehicle_ahead_speed_mps = ahead[0]
                flags.vehicles_ahead = ahead
        return SensorReadings(
            tick=tick, time_s=tick * self.dt_s,
            gps_xy=None if fix is None else fix.xy, gps_time_s=float("nan") if fix is None else fix.measured_time_s,
            compass_rad=compass, odometry_increment_m=increment, visual_heading_increment_rad=vo,
            energy_J=float(true_state.energy_J), speed_mps=float(true_state.v), camera=detections, lidar=lidar,
            flags=flags, collisions=self.collisions, contact_ticks=self.contact_ticks, contact_kind=kind,
            contact_other_id=other, teleported=teleported,
            odometry_xy=(self._odo_x, self._odo_y))

    def _path_index(self, x: float, y: float, teleported: bool) -> int:
        """The path sample nearest the car, searched ahead of the last one as far as the car can have driven."""
        xy = self._path_xy
        reach_m = (self._tick - self._path_k_tick + 1) * self._v_max_mps * self.dt_s * 1.5 + 2.0
        if teleported:
            lo, hi = 0, len(xy)
        elif not self._path_located:
            # a new path starts at the car: its first stretch (not a loop's end, which may come back here)
            lo = 0
            hi = int(np.searchsorted(self._path_s, self._path_s[0] + PATH_LOCATE_M + reach_m, side="right"))
        else:
            spacing = self._path.sample_spacing_m if self._path.sample_spacing_m > 0 else 0.05
            lo, hi = self._path_k, self._path_k + int(math.ceil(reach_m / spacing)) + 1
        seg = xy[lo:min(len(xy), hi)]
        self._path_k = lo + int(np.argmin((seg[:, 0] - x) ** 2 + (seg[:, 1] - y) ** 2))
        self._path_k_tick = self._tick
        self._path_located = True
        return self._path_k

    def _persons_collision(self, snap: TrafficSnapshot, x: float, y: float, th: float, v: float) -> bool:
        """Walking persons near the car: N7 with both moving at their present velocities."""
        if not len(snap.persons_xy):
            return False
        c, s = math.cos(th), math.sin(th)
        fx, fy = x + c * self.car.front_offset_m, y + s * self.car.front_offset_m
        dx, dy = snap.persons_xy[:, 0] - fx, snap.persons_xy[:, 1] - fy
        near = dx * dx + dy * dy < PERSON_PREDICTION_RADIUS_M ** 2
        if not near.any():
            return False
        rel = np.stack([c * dx[near] + s * dy[near], -s * dx[near] + c * dy[near]], axis=-1)
        n = len(snap.persons_xy)
        heading = snap.persons_heading if len(snap.persons_heading) == n else np.zeros(n)
        speed = snap.persons_speed if len(snap.persons_speed) == n else np.zeros(n)
        h, sp = heading[near] - th, speed[near]
        vel = np.stack([sp * np.cos(h), sp * np.sin(h)], axis=-1)
        return moving_collision(rel, vel, v, self.dt_s, PERSON_RADIUS_M)

    def _flags(self, detections: list[CameraDetection], cam_codes: np.ndarray, lidar: LidarReturns,
               body_codes: np.ndarray, body_zones: np.ndarray, true_state: VehicleState) -> EventFlags:
        f = EventFlags()
        limits: list[tuple[float, float]] = []
        for d in detections:                       # sorted nearest first
            code = d.code
            if code == _PERSON or not self._on_route(d.zone_index):
                continue
            if code == _CROSSWALK and not f.crosswalk:
                f.crosswalk, f.crosswalk_distance_m = True, d.distance_m
            elif code == _LIGHT and not f.red_light and d.light in STOP_LIGHTS:
                f.red_light, f.red_light_distance_m = True, d.distance_m
            elif code == _STOP and not f.stop_sign:
                f.stop_sign, f.stop_sign_distance_m = True, d.distance_m
            elif code == _LIMIT:
                limits.append((d.distance_m, self._speed_limit_of_zone.get(d.zone_index, self._default_limit_mps)))
        in_zone = body_codes == _LIMIT
        if in_zone.any():
            for z in np.unique(body_zones[in_zone]):
                limits.append((0.0, self._speed_limit_of_zone.get(int(z), self._default_limit_mps)))
        if limits:
            f.speed_limit = True
            f.speed_limit_mps = min(v for _, v in limits)
            f.speed_limit_distance_m = min(d for d, _ in limits)
        persons_seen = any(d.code == _PERSON for d in detections)  # the camera names persons when it sees any
        persons = (cam_codes == _PERSON) & self._cam_in_corridor if persons_seen else None
        if persons is not None and persons.any():
            f.person = True
            f.person_distance_m = float(self._cam_pts[persons, 0].min() - self.car.front_offset_m)
        f.obstacle_distance_m = lidar.nearest_m()
        f.energy_empty = float(true_state.energy_J) <= 0.0
        return f
