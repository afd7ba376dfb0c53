"""Import sanity: car lanes too narrow for the car, and the road a car needs through a junction.

OSM width tags give netconvert car lanes of 1.6 m on some campuses; a car of
1.51 m on such a lane touches the road edge on every wobble. A car lane
narrower than :func:`min_car_lane_width_m` (the car's width, twice the
collision threshold and 0.6 m to steer in) is widened at import to exactly
that width (a netconvert patch of the built net), and no more.

Through a junction a car on an internal lane's centre sweeps wider than its
width where the lane turns: the front corner on the outside of the turn runs
on a circle of radius sqrt((r + w/2)^2 + F^2) around the turn centre
(r = the lane's turning radius, F = rear axle to front bumper).
:func:`swept_width_m` is the band the raster paints along internal lanes
(:func:`raster_band_m`: a cell more each side where the sweep nears the lane's
edge), and over the first front overhang of the lane each leads to, where the
front, still yawed from the turn, overhangs it.
A normal lane can bend as tightly inside an edge (a geometry point of the OSM
way, no junction): where its sweep comes within a raster cell of the lane's
edge on either side (a thick polyline is rasterised up to a cell narrower than
its width, and the smoothed path takes the bend a little tighter than the lane's
vertices), :func:`bend_sweeps` gives the raster a band from the segment before
that vertex to a front overhang past the one after: the larger of sweep and lane
width, one cell more each side.
"""

from __future__ import annotations

import math

import numpy as np

from cosim.world.net_lanes import car_edges, is_car_lane
from cosim.world.polyline import arc_length, point_at_arc_length

#: room to steer in on top of the car's width and the collision threshold on both sides (m)
STEERING_ROOM_M = 0.6
#: the car the import assumes (the scenario default: VehicleConfig's width, threshold, wheelbase + front overhang)
DEFAULT_CAR_WIDTH_M = 1.508
DEFAULT_COLLISION_THRESHOLD_M = 0.1
DEFAULT_FRONT_OFFSET_M = 2.2 + 0.566
DEFAULT_MIN_TURN_RADIUS_M = 2.2


def min_car_lane_width_m(car_width_m: float = DEFAULT_CAR_WIDTH_M,
                         collision_threshold_m: float = DEFAULT_COLLISION_THRESHOLD_M) -> float:
    """The narrowest car lane the import keeps: car width + 2 x collision threshold + 0.6 m."""
    return car_width_m + 2.0 * collision_threshold_m + STEERING_ROOM_M


def narrow_car_lanes(net, min_width_m: float) -> list[tuple[str, int, float]]:
    """(edge id, lane index, width) of every normal car lane narrower than ``min_width_m``."""
    out = []
    for e in car_edges(net):
        for lane in e.getLanes():
            if is_car_lane(lane) and lane.getWidth() < min_width_m - 1e-9:
                out.append((e.getID(), lane.getIndex(), float(lane.getWidth())))
    return out


def widening_patch_xml(lanes: list[tuple[str, int, float]], width_m: float) -> str:
    """A netconvert edge patch setting each of ``lanes`` to ``width_m``."""
    by_edge: dict[str, list[int]] = {}
    for edge, index, _ in lanes:
        by_edge.setdefault(edge, []).append(index)
    body = "".join(f'    <edge id="{_xml(e)}">' + "".join(f'<lane index="{i}" width="{width_m:.3f}"/>' for i in idx)
                   + "</edge>\n" for e, idx in sorted(by_edge.items()))
    return "<edges>\n" + body + "</edges>\n"


def _xml(text: str) -> str:
    return text.replace("&", "&amp;").replace('"', "&quot;").replace("<", "&lt;")


def min_turn_radius_of(shape_xy: np.ndarray) -> float:
    """The smallest circumradius of three consecutive vertices of a polyline (inf when straight)."""
    p = np.asarray(shape_xy, float)
    if len(p) < 3:
        return math.inf
    a, b, c = p[:-2], p[1:-1], p[2:]
    ab, bc, ca = (np.hypot(*(b - a).T), np.hypot(*(c - b).T), np.hypot(*(a - c).T))
    cross = np.abs((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
    with np.errstate(divide="ignore", invalid="ignore"):
        r = ab * bc * ca / (2.0 * cross)
    r = r[np.isfinite(r)]
    return float(r.min()) if len(r) else math.inf


def swept_width_m(turn_radius_m: float, car_width_m: float = DEFAULT_CAR_WIDTH_M,
                  collision_threshold_m: float = DEFAULT_COLLISION_THRESHOLD_M,
                  front_offset_m: float = DEFAULT_FRONT_OFFSET_M,
                  min_turn_radius_m: float = DEFAULT_MIN_TURN_RADIUS_M) -> float:
    """Width of the band (centred on the lane) that holds the grown body of a car whose rear axle follows it.

    Twice the larger of the half width (inside) and the outer front corner's reach beyond the path.
    """
    half = 0.5 * car_width_m + collision_threshold_m
    if not math.isfinite(turn_radius_m):
        return 2.0 * half
    r = max(turn_radius_m, min_turn_radius_m)
    outer = math.hypot(r + half, front_offset_m) - r
    return 2.0 * max(half, outer)


def raster_band_m(swept_m: float, lane_width_m: float, resolution_m: float) -> float:
    """The width the raster paints for a lane whose car sweeps ``swept_m``: the lane's own width, or, where the
    sweep comes within a cell of its edge, the larger of the two plus one cell each side (a thick polyline
    is rasterised up to a cell narrower than its width)."""
    if swept_m > lane_width_m - 2.0 * resolution_m:
        return max(swept_m, lane_width_m) + 2.0 * resolution_m
    return lane_width_m


def vertex_turn_radius_m(a: np.ndarray, b: np.ndarray, c: np.ndarray, lane_width_m: float) -> float:
    """The widest turn a path inside the lane can take at vertex ``b`` of a lane's polyline (a, b, c).

    The smaller of the vertices' circumradius and the radius of the arc tangent to both legs whose middle
    cuts the corner by a quarter of the lane's width, r = (w/4) / (sec(turn/2) - 1) (the smoothed paths
    cut corners by 0.47-0.73 m in 3.2 m lanes), never below the car's minimum turning radius: at a corner
    between long straight legs the circumradius is large, but the path turns about that tightly.
    """
    d1, d2 = b - a, c - b
    turn = abs(math.atan2(d1[0] * d2[1] - d1[1] * d2[0], float(d1 @ d2)))
    r_circ = min_turn_radius_of(np.array([a, b, c]))
    if turn < 1e-6:
        return r_circ
    r_cut = 0.25 * lane_width_m / (1.0 / math.cos(0.5 * turn) - 1.0) if turn < math.pi - 1e-6 else 0.0
    return max(min(r_circ, r_cut), DEFAULT_MIN_TURN_RADIUS_M)


def bend_sweeps(shape_xy: np.ndarray, lane_width_m: float, resolution_m: float,
                front_offset_m: float = DEFAULT_FRONT_OFFSET_M) -> list[tuple[np.ndarray, float]]:
    """(polyline, band width) around every vertex where the car's sweep nears the lane's edge.

    Near: the sweep at the vertex's turn radius (:func:`vertex_turn_radius_m`) is wider than the lane less
    a raster cell each side. The band runs over the turn (the arc's tangent length each side of the vertex)
    and on for the front overhang and a metre (the front, still yawed from the bend, overhangs the lane
    beyond it), a metre before; its width is the larger of sweep and lane width plus a raster cell each side.
    """
    p = np.asarray(shape_xy, float)
    s = arc_length(p) if len(p) else np.zeros(0)
    out = []
    for i in range(1, len(p) - 1):
        r = vertex_turn_radius_m(p[i - 1], p[i], p[i + 1], lane_width_m)
        band_m = raster_band_m(swept_width_m(r), lane_width_m, resolution_m)
        if band_m <= lane_width_m:
            continue
        d1, d2 = p[i] - p[i - 1], p[i + 1] - p[i]
        turn = abs(math.atan2(d1[0] * d2[1] - d1[1] * d2[0], float(d1 @ d2)))
        tangent_m = r * math.tan(0.5 * min(turn, math.pi - 1e-3))
        s0 = max(0.0, float(s[i]) - tangent_m - 1.0)
        s1 = min(float(s[-1]), float(s[i]) + tangent_m + front_offset_m + 1.0)
        inner = [q for q, sq in zip(p, s) if s0 < sq < s1]
        band_xy = np.vstack([point_at_arc_length(p, s0)] + inner + [point_at_arc_length(p, s1)])
        out.append((band_xy, band_m))
    return out
