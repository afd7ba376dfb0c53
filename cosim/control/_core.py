"""Compiled kernels shared by the controllers, the kinematic car and the stp tuner.

Everything here is a numba ``njit`` function over float64 arrays and scalars, so
the same code runs per tick from :class:`cosim.control.Controller` and inside
the whole-path simulation loop that :func:`cosim.control.tune_stp` repeats for
every candidate. Parameters travel as one float64 vector indexed by the
``P_*`` constants (numba-friendly, cheap to pickle to worker processes).

Seed references (../shared/reference/seed-algorithms.md): C1 vehicle model,
C5 avatar, C7 path complexity, C8 controller; departures are marked DEPART.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

KIND_AVATAR = 0
KIND_STANLEY = 1
KIND_PURE_PURSUIT = 2
KIND_CODES = {"avatar": KIND_AVATAR, "stanley": KIND_STANLEY, "pure_pursuit": KIND_PURE_PURSUIT}

# indices into the parameter vector
P_DT = 0
P_WHEELBASE = 1
P_PHI_MAX = 2
P_RATE_MAX = 3
P_GAIN = 4
P_ACCEL = 5
P_V_MAX = 6
P_AHEAD_M = 7            # avatar look-ahead distance, ceil(1/stp) samples
P_STEER_V_FLOOR = 8
P_COMPLEXITY_M = 9       # C7 window (10 m)
P_STANLEY_K = 10
P_STANLEY_SOFT = 11
P_PP_GAIN = 12
P_PP_MIN = 13
P_BRAKE_FRACTION = 14
P_GOAL_TOL = 15
P_AVATAR_HORIZON = 16    # 0: the seed's wheel law atan(L*dtheta/v); > 0: atan(L*dtheta/(h*d_avatar))
P_SPEED_WHEEL = 17       # 0: speed tiers use the commanded wheel angle (seed); 1: the path's
P_AVATAR_LEAD_S = 18     # the avatar is at least v * lead ahead (a time gap at the car's speed)
P_SPEED_RAMP = 19        # kinematic car: 0 holds the new speed over the tick (seed C1); 1 ramps to it (the FMU)
N_PARAMS = 20

#: wheel law "distance": atan(L*dtheta / (0.75*d)); with dtheta the seed's mean of the two
#: heading errors it gives exactly the circle's wheel angle atan(L/R) on a circle of any radius
DISTANCE_LAW_HORIZON = 0.75

#: stretch ahead of the car over which the path's own wheel angle is measured (speed tiers)
PATH_WHEEL_STRETCH_M = 2.0

GRAVITY_MPS2 = 9.81
STOP_TOLERANCE_M = 0.05   # a planned stop closer than this is reached: command 0
CREEP_SPEED_MPS = 0.2     # smallest speed while still short of a planned stop point
STANDSTILL_MPS = 0.05
STANDING_TOLERANCE_M = 0.15  # a standing car this close to its stop point has arrived


@njit(cache=True)
def wrap(a):
    """Wrap radians to (-pi, pi]."""
    w = (a + math.pi) % (2.0 * math.pi) - math.pi
    if w == -math.pi:
        return math.pi
    return w


@njit(cache=True)
def clamp(v, lo, hi):
    return lo if v < lo else (hi if v > hi else v)


@njit(cache=True)
def nearest_index(xy, k_start, x, y, window):
    """Index of the sample nearest to (x, y) among k_start..k_start+window (progress is monotone, C5)."""
    n = xy.shape[0]
    k_end = min(n - 1, k_start + window)
    best = k_start
    best_d2 = 1e300
    for k in range(k_start, k_end + 1):
        dx = xy[k, 0] - x
        dy = xy[k, 1] - y
        d2 = dx * dx + dy * dy
        if d2 < best_d2:
            best_d2 = d2
            best = k
    return best


@njit(cache=True)
def project(xy, s_m, k, x, y):
    """Project (x, y) on the path segment next to sample k.

    Returns (arc length of the foot point, signed lateral offset of the point,
    left of the path positive, segment heading). Before the first and past the
    last sample the end segments are extended, so the remaining distance can go
    negative after an overshoot.
    """
    n = xy.shape[0]
    if n < 2:
        return s_m[0], 0.0, 0.0
    a = min(k, n - 2)
    # prefer the segment behind k when the point lies behind sample k
    if k > 0 and k <= n - 2:
        tx = xy[k + 1, 0] - xy[k, 0]
        ty = xy[k + 1, 1] - xy[k, 1]
        if (x - xy[k, 0]) * tx + (y - xy[k, 1]) * ty < 0.0:
            a = k - 1
    tx = xy[a + 1, 0] - xy[a, 0]
    ty = xy[a + 1, 1] - xy[a, 1]
    seg = math.hypot(tx, ty)
    if seg <= 0.0:
        return s_m[a], math.hypot(x - xy[a, 0], y - xy[a, 1]), 0.0
    ux = tx / seg
    uy = ty / seg
    px = x - xy[a, 0]
    py = y - xy[a, 1]
    along = px * ux + py * uy
    lateral = ux * py - uy * px
    if 0 < a < n - 2:
        along = clamp(along, 0.0, seg)
    elif a == 0 and n > 2:
        along = min(along, seg)
    elif a == n - 2 and n > 2:
        along = max(along, 0.0)
    return s_m[a] + along, lateral, math.atan2(uy, ux)


@njit(cache=True)
def point_at(xy, heading, s_m, s_query):
    """Path point and heading at arc length s_query, extended straight past the ends."""
    n = xy.shape[0]
    if s_query >= s_m[n - 1]:
        extra = s_query - s_m[n - 1]
        h = heading[n - 1]
        return xy[n - 1, 0] + extra * math.cos(h), xy[n - 1, 1] + extra * math.sin(h), h
    if s_query <= s_m[0]:
        return xy[0, 0], xy[0, 1], heading[0]
    j = np.searchsorted(s_m, s_query) - 1
    j = max(0, min(j, n - 2))
    ds = s_m[j + 1] - s_m[j]
    t = 0.0 if ds <= 0.0 else (s_query - s_m[j]) / ds
    px = xy[j, 0] + t * (xy[j + 1, 0] - xy[j, 0])
    py = xy[j, 1] + t * (xy[j + 1, 1] - xy[j, 1])
    h = heading[j] + t * wrap(heading[j + 1] - heading[j])
    return px, py, wrap(h)


@njit(cache=True)
def heading_change_ahead(heading, s_m, k, window_m):
    """C7: mean heading over the next window_m of path minus the heading at k.

    DEPART: the seed averages raw atan2 values, so a path near +-pi looks like a
    sharp curve; here each sample's heading is taken relative to heading[k]
    (wrapped) before averaging.
    """
    n = heading.shape[0]
    h0 = heading[k]
    total = 0.0
    count = 0
    s_end = s_m[k] + window_m
    j = k
    while j < n and s_m[j] <= s_end:
        total += wrap(heading[j] - h0)
        count += 1
        j += 1
    if count == 0:
        return 0.0
    return total / count


@njit(cache=True)
def path_wheel_angle(heading, s_m, k, stretch_m, wheelbase_m):
    """Wheel angle the path itself needs over the next stretch_m: atan(L * mean curvature), >= 0."""
    n = heading.shape[0]
    j = k
    while j < n - 1 and s_m[j] - s_m[k] < stretch_m:
        j += 1
    ds = s_m[j] - s_m[k]
    if ds <= 0.0:
        return 0.0
    return math.atan(wheelbase_m * abs(wrap(heading[j] - heading[k])) / ds)


@njit(cache=True)
def avatar_wheel_angle(x, y, theta, v, phi, ax, ay, ah, p):
    """C8 steps 3-6: ideal heading, mean heading demand, ideal wheel angle, anti-flip.

    DEPART: the ideal heading is atan2(dy, dx) (the seed divides both by v,
    which quantises it to odd multiples of 45 deg after a stop). Wheel law:
    the seed's atan(L*dtheta/v) (turn by dtheta in one second; v floored so a
    standing start does not saturate) when P_AVATAR_HORIZON is 0, else
    atan(L*dtheta/(h*d)) with d the distance to the avatar (turn by dtheta
    while covering h*d). On a circle of radius R, with the car on it, the two
    heading errors are d/R and d/(2R), their mean 3d/(4R), so h = 0.75 gives
    tan(phi) = L/R: no steady-state offset at any speed or radius, where the
    speed law leaves an offset that depends on v.
    """
    dx = ax - x
    dy = ay - y
    theta_ideal = math.atan2(dy, dx)
    d_theta = 0.5 * (wrap(ah - theta) + wrap(theta_ideal - theta))
    if p[P_AVATAR_HORIZON] > 0.0:
        horizon = p[P_AVATAR_HORIZON] * max(math.hypot(dx, dy), 1e-3)
    else:
        horizon = max(v, p[P_STEER_V_FLOOR])
    phi_max = p[P_PHI_MAX]
    phi_id = clamp(math.atan2(p[P_WHEELBASE] * d_theta, horizon), -phi_max, phi_max)
    # anti-flip (C8 step 6): do not swing the wheel from one stop to the other
    if phi_id >= phi_max and phi < -phi_max / 4.0:
        phi_id = -phi_max
    elif phi_id <= -phi_max and phi > phi_max / 4.0:
        phi_id = phi_max
    return phi_id


@njit(cache=True)
def front_axle_path(xy, heading, wheelbase_m):
    """Where the front axle is when the rear axle is on each path sample with its heading (Stanley's path)."""
    out = np.empty_like(xy)
    for k in range(xy.shape[0]):
        out[k, 0] = xy[k, 0] + wheelbase_m * math.cos(heading[k])
        out[k, 1] = xy[k, 1] + wheelbase_m * math.sin(heading[k])
    return out


@njit(cache=True)
def track(kind, xy, heading, s_m, xy_front, k_ref, k_front, x, y, theta, v, phi, p):
    """One tick of path geometry and steering for controller ``kind``.

    ``xy_front`` is :func:`front_axle_path` of the path (used by Stanley only):
    the path is the rear axle's, and Stanley steers the front axle, so it
    follows the front axle's trace; on the rear-axle path itself it would cut
    every curve by about L^2/(2R).

    Returns (k_ref, k_front, target index, lateral offset [m, left +],
    heading error [rad, path - car], target wheel angle [rad], heading change
    ahead [rad], distance to the avatar / goal point [m, inf for Stanley],
    remaining path length [m], arc length of the car [m], wheel angle for the
    speed tiers [rad]).

    DEPART (P_SPEED_WHEEL = 1, the default): the speed tiers judge the wheel
    angle the path needs over the next 2 m, not the commanded one: the command
    carries the estimate's noise (0.05 m of noise at 0.6 m look-ahead is
    several degrees), so the seed's |phi| < 0.01 rad straight tier would
    almost never hold on a noisy straight.
    """
    n = xy.shape[0]
    spacing = s_m[n - 1] / max(n - 1, 1)
    window = int(math.ceil(2.0 * p[P_DT] * max(p[P_V_MAX], v) / max(spacing, 1e-9))) + 1
    k_ref = nearest_index(xy, k_ref, x, y, window)
    s_car, lateral, _ = project(xy, s_m, k_ref, x, y)
    heading_error = wrap(heading[k_ref] - theta)
    remaining = s_m[n - 1] - s_car
    theta_safe = heading_change_ahead(heading, s_m, k_ref, p[P_COMPLEXITY_M])
    phi_max = p[P_PHI_MAX]
    wheelbase = p[P_WHEELBASE]
    target_index = k_ref
    if kind == KIND_AVATAR:
        # DEPART: the seed's look-ahead is ceil(1/stp) samples at any speed; here it is at least the
        # distance the car covers in P_AVATAR_LEAD_S, which keeps short look-aheads stable at speed
        ahead = max(p[P_AHEAD_M], v * p[P_AVATAR_LEAD_S])
        ax, ay, ah = point_at(xy, heading, s_m, s_car + ahead)
        target_index = min(n - 1, k_ref + int(round(ahead / max(spacing, 1e-9))))
        phi_target = avatar_wheel_angle(x, y, theta, v, phi, ax, ay, ah, p)
        dist_target = math.hypot(ax - x, ay - y)
    elif kind == KIND_STANLEY:
        fx = x + wheelbase * math.cos(theta)
        fy = y + wheelbase * math.sin(theta)
        k_front = nearest_index(xy_front, max(k_front, k_ref - 2), fx, fy, window + 2)
        _, lat_f, tangent_f = project(xy_front, s_m, k_front, fx, fy)
        target_index = k_front
        # heading error against the front trace's tangent: on a circle it already holds the wheel angle
        psi = wrap(tangent_f - theta)
        phi_target = psi - math.atan2(p[P_STANLEY_K] * lat_f, p[P_STANLEY_SOFT] + v)
        phi_target = clamp(phi_target, -phi_max, phi_max)
        dist_target = math.inf
    else:
        ld = max(p[P_PP_MIN], p[P_PP_GAIN] * v)
        gx, gy, _ = point_at(xy, heading, s_m, s_car + ld)
        target_index = min(n - 1, k_ref + int(round(ld / max(spacing, 1e-9))))
        alpha = wrap(math.atan2(gy - y, gx - x) - theta)
        dist_target = math.hypot(gx - x, gy - y)
        phi_target = clamp(math.atan2(2.0 * wheelbase * math.sin(alpha), max(dist_target, 1e-6)),
                           -phi_max, phi_max)
    if p[P_SPEED_WHEEL] > 0.0:
        phi_speed = path_wheel_angle(heading, s_m, k_ref, PATH_WHEEL_STRETCH_M, wheelbase)
    else:
        phi_speed = phi_target
    return (k_ref, k_front, target_index, lateral, heading_error, phi_target, theta_safe,
            dist_target, remaining, s_car, phi_speed)


@njit(cache=True)
def seed_speed(theta_safe, phi_target, dist_target):
    """C8 step 7: speed tiers from the heading change ahead and the wheel angle.

    Returns (speed, tier): tier 0 = straight (10 x distance to the avatar), 1-3 = curve tiers.
    """
    a = abs(theta_safe)
    b = abs(phi_target)
    if a < 0.1 and b < 0.01:
        return 10.0 * dist_target, 0
    if a < 0.15 and b < 0.1:
        return 3.0, 1
    if a < 0.2 and b < 0.2:
        return 2.0, 2
    return 1.0, 3


@njit(cache=True)
def stop_speed(distance_m, decel_mps2, dt):
    """Largest speed from which a stop within distance_m is still possible.

    The discrete form of v^2/(2a): commands falling by decel*dt per tick, each
    held for dt, cover exactly distance_m (DEPART: the seed has no planned stop).
    """
    if distance_m <= STOP_TOLERANCE_M:
        return 0.0
    half = 0.5 * decel_mps2 * dt
    v = -half + math.sqrt(half * half + 2.0 * decel_mps2 * distance_m)
    return max(v, min(CREEP_SPEED_MPS, distance_m / dt))


@njit(cache=True)
def stop_speed_from(distance_m, v_now, decel_mps2, dt):
    """:func:`stop_speed` for a car now at v_now whose speed may ramp within the tick.

    A car that holds the command over the tick (the seed's model) covers
    v_cmd*dt; one whose speed ramps from v_now to v_cmd (the vehicle FMU)
    covers (v_now + v_cmd)/2*dt, up to v_now*dt/2 more. Planning on the
    distance minus v_now*dt/2 stops both in time (the held car a little early
    while fast, by next to nothing at the end, where v_now is small). A car
    already standing within STANDING_TOLERANCE_M of the point stays put
    rather than creeping the last centimetres.
    """
    if v_now <= STANDSTILL_MPS and distance_m <= STANDING_TOLERANCE_M:
        return 0.0
    return stop_speed(distance_m - 0.5 * v_now * dt, decel_mps2, dt)


@njit(cache=True)
def headway_stop_speed(distance_m, headway_s, v_now, decel_mps2, dt):
    """:func:`stop_speed_from` with a time headway: the largest v that stops within distance_m - headway_s*v.

    Solving for the command itself (rather than taking the headway at the present speed) keeps the
    headway term out of the loop gain: with headway_s*v_now the limit would fall by about
    headway * decel / v per m/s of speed gained, which rings for any headway above ~v/decel.
    With headway_s = 0 it is :func:`stop_speed_from`.
    """
    if v_now <= STANDSTILL_MPS and distance_m <= STANDING_TOLERANCE_M:
        return 0.0
    d = distance_m - 0.5 * v_now * dt
    if d <= STOP_TOLERANCE_M:
        return 0.0
    b = 0.5 * decel_mps2 * dt + decel_mps2 * headway_s
    v = -b + math.sqrt(b * b + 2.0 * decel_mps2 * d)
    return max(v, min(CREEP_SPEED_MPS, d / dt))


@njit(cache=True)
def approach_speed(distance_m, v_final, decel_mps2, dt):
    """Largest speed from which the car is down to v_final one tick before distance_m.

    The stop staircase of :func:`stop_speed` shifted so that it passes v_final
    v_final*dt before the point: the car crosses it at v_final, not faster.
    """
    if v_final <= 0.0:
        return stop_speed(distance_m, decel_mps2, dt)
    d_final = v_final * v_final / (2.0 * decel_mps2) + 0.5 * v_final * dt
    d = distance_m - v_final * dt + d_final
    half = 0.5 * decel_mps2 * dt
    return max(v_final, -half + math.sqrt(half * half + 2.0 * decel_mps2 * max(d, 0.0)))


@njit(cache=True)
def finish(v_target, v_prev_cmd, phi_target, phi, accel, brake, dt, gain, rate_max):
    """C8 steps 10-11: speed rate limits, then the P steering-rate law (0 when standing)."""
    v = min(v_target, v_prev_cmd + accel * dt)
    v = max(v, v_prev_cmd - brake * dt)
    v = max(v, 0.0)
    if v <= 0.0:
        return 0.0, 0.0
    return v, clamp(gain * (phi_target - phi), -rate_max, rate_max)


@njit(cache=True)
def car_step(x, y, theta, phi, v, v_cmd, steer_rate_cmd, mu, p):
    """C1 kinematic car, explicit Euler over dt, with speed limited by accel and by mu*g braking.

    The heading uses the wheel angle before the step (as the seed); theta is
    wrapped (DEPART: the seed leaves it unwrapped).
    """
    dt = p[P_DT]
    v_new = clamp(v_cmd, v - mu * GRAVITY_MPS2 * dt, v + p[P_ACCEL] * dt)
    v_new = max(v_new, 0.0)
    rate = clamp(steer_rate_cmd, -p[P_RATE_MAX], p[P_RATE_MAX])
    v_move = 0.5 * (v + v_new) if p[P_SPEED_RAMP] > 0.0 else v_new
    x_new = x + v_move * math.cos(theta) * dt
    y_new = y + v_move * math.sin(theta) * dt
    theta_new = wrap(theta + v_move / p[P_WHEELBASE] * math.tan(phi) * dt)
    phi_new = clamp(phi + rate * dt, -p[P_PHI_MAX], p[P_PHI_MAX])
    return x_new, y_new, theta_new, phi_new, v_new


@njit(cache=True)
def simulate_path(kind, xy, heading, s_m, p, mu, max_ticks, abort_error_m,
                  position_sigma_m, heading_sigma_rad, seed):
    """Drive the kinematic car along the whole path with no events (the seed's FindStep loop).

    The controller sees the true pose plus white Gaussian noise (position_sigma_m
    per axis, heading_sigma_rad; numba's generator seeded with ``seed``), standing
    in for the navigation estimate; the error is measured on the true pose.
    Starts on the first sample with the first heading, standing. Returns
    (max |cross-track| [m], rms cross-track [m], rms heading error [rad],
    ticks, reached goal). Stops early once the error exceeds abort_error_m.
    """
    np.random.seed(seed)
    x = xy[0, 0]
    y = xy[0, 1]
    theta = heading[0]
    phi = 0.0
    v = 0.0
    v_cmd = 0.0
    k_ref = 0
    k_front = 0
    k_true = 0
    max_err = 0.0
    sum_sq = 0.0
    sum_sq_h = 0.0
    dt = p[P_DT]
    n = xy.shape[0]
    spacing = s_m[n - 1] / max(n - 1, 1)
    window = int(math.ceil(2.0 * dt * p[P_V_MAX] / max(spacing, 1e-9))) + 1
    brake = mu * GRAVITY_MPS2
    brake_plan = brake * p[P_BRAKE_FRACTION]
    xy_front = front_axle_path(xy, heading, p[P_WHEELBASE])
    noisy = position_sigma_m > 0.0 or heading_sigma_rad > 0.0
    ticks = 0
    reached = False
    for t in range(max_ticks):
        # error of the true pose
        k_true = nearest_index(xy, k_true, x, y, window)
        _, lateral, _ = project(xy, s_m, k_true, x, y)
        heading_error = wrap(heading[k_true] - theta)
        err = abs(lateral)
        ticks = t + 1
        sum_sq += err * err
        sum_sq_h += heading_error * heading_error
        if err > max_err:
            max_err = err
        if err > abort_error_m:
            break
        ex = x
        ey = y
        eth = theta
        if noisy:
            ex += position_sigma_m * np.random.standard_normal()
            ey += position_sigma_m * np.random.standard_normal()
            eth = wrap(eth + heading_sigma_rad * np.random.standard_normal())
        (k_ref, k_front, _, _, _, phi_target, theta_safe,
         dist_target, remaining, _, phi_speed) = track(kind, xy, heading, s_m, xy_front, k_ref, k_front,
                                                      ex, ey, eth, v, phi, p)
        v_tier, _ = seed_speed(theta_safe, phi_speed, dist_target)
        v_target = min(v_tier, p[P_V_MAX], stop_speed_from(remaining, v, brake_plan, dt))
        v_cmd, rate = finish(v_target, v_cmd, phi_target, phi, p[P_ACCEL], brake, dt, p[P_GAIN], p[P_RATE_MAX])
        if v_cmd == 0.0 and v <= STANDSTILL_MPS and remaining <= p[P_GOAL_TOL]:
            reached = True
            break
        x, y, theta, phi, v = car_step(x, y, theta, phi, v, v_cmd, rate, mu, p)
    m = max(ticks, 1)
    return max_err, math.sqrt(sum_sq / m), math.sqrt(sum_sq_h / m), ticks, reached
