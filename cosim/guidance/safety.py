"""Safety matrix: where the car's reference point may go, and how much a cell costs.

Two builders over a road mask (every non-zero occupancy code is road):

* :func:`seed_safety_matrix` — the seed's rule (spec G4), bit for bit: a
  forbidden disk of ``ceil(d_f/s)`` px must be all road, then an admissible
  mask convolved with a log-shaped kernel, scaled to 0..255.
* :func:`safety_layers` — the default: Euclidean distance transforms in
  metres. A cell is admissible when every off-road cell is farther than the
  forbidden distance (a disk around each off-road cell); the cost weight rises
  from 0 (deeper than the safe distance inside the admissible area) to 1 at its
  border, so a cost multiplier ``1 + w`` reaches 2x, as in the seed.

Both return the same :class:`SafetyLayers` so the planner and the plots do not
care which one made them.
"""

from __future__ import annotations

import functools
import math

import cv2
import numpy as np

#: cv2.filter2D switches to a DFT (inexact) from this kernel area on; below it sums directly
_CV2_DIRECT_MAX_AREA = 49


class SafetyLayers:
    """Per-pixel planning layers, all of the grid's shape.

    ``admissible``: where the reference point may be. ``weight``: ``w`` in
    [0, 1) on admissible cells, 1 elsewhere (cost multiplier ``1 + w``).
    ``safe``: the seed-style 0..255 matrix (0 = not drivable). The default
    builder keeps only a distance map and computes ``weight``/``safe`` when
    first asked (the planner needs them at its nodes only: :meth:`weight_at`).
    """

    def __init__(self, admissible: np.ndarray, forbidden_distance_m: float, safe_distance_m: float,
                 safe: np.ndarray | None = None, weight: np.ndarray | None = None,
                 road_distance_m: np.ndarray | None = None):
        self.admissible = admissible
        self.forbidden_distance_m = forbidden_distance_m
        self.safe_distance_m = safe_distance_m
        self._safe = safe
        self._weight = weight
        self._dist = road_distance_m

    def _weight_from_dist(self, dist: np.ndarray, adm: np.ndarray) -> np.ndarray:
        # depth inside the admissible area = distance to off-road minus the forbidden distance
        # (exact for Euclidean erosion by a disk)
        if self.safe_distance_m > 0:
            w = np.clip(1.0 - (dist - self.forbidden_distance_m) / self.safe_distance_m, 0.0, MAX_ADMISSIBLE_WEIGHT)
        else:
            w = np.zeros(dist.shape)
        return np.where(adm, w, 1.0)

    def weight_at(self, rows: slice, cols: slice) -> np.ndarray:
        """``weight[rows, cols]`` without computing the full-resolution layer."""
        if self._weight is not None or self._dist is None:
            return np.ascontiguousarray(self.weight[rows, cols], dtype=np.float64)
        return self._weight_from_dist(self._dist[rows, cols].astype(np.float64), self.admissible[rows, cols])

    @property
    def weight(self) -> np.ndarray:
        if self._weight is None:
            self._weight = self._weight_from_dist(self._dist.astype(np.float64), self.admissible)
        return self._weight

    @property
    def safe(self) -> np.ndarray:
        if self._safe is None:
            self._safe = np.where(self.admissible, np.maximum(1, np.rint(255.0 * (1.0 - self.weight))),
                                  0).astype(np.uint8)
        return self._safe


#: admissible cells keep w < 1, so that 'w != 1' and 'safe > 0' agree as in the seed
MAX_ADMISSIBLE_WEIGHT = 1.0 - 1.0 / 255.0


def _disk_offsets_kernel(radius_px: int) -> np.ndarray:
    """(2R+1)^2 window, 1 where dx^2 + dy^2 < R^2 (strict), as the seed builds it."""
    o = np.arange(-radius_px, radius_px + 1)
    xx, yy = np.meshgrid(o, o)
    return (xx * xx + yy * yy < radius_px * radius_px).astype(np.int32)


def _seed_safety_kernel(safe_distance_m: float, resolution_m: float) -> np.ndarray:
    """u(r) = f(sqrt(2) R_s - r), f(z) = ln(1+z)/ln(1+S) capped at 1 (spec G4 step 4)."""
    radius_px = math.ceil(safe_distance_m / resolution_m)
    s_px = safe_distance_m / resolution_m
    o = np.arange(-radius_px, radius_px + 1)
    xx, yy = np.meshgrid(o, o)
    z = math.sqrt(2.0) * radius_px - np.sqrt(xx * xx + yy * yy)
    with np.errstate(divide="ignore", invalid="ignore"):
        f = np.log1p(z) / math.log1p(s_px) if s_px > 0 else np.ones_like(z)
    return np.where(z >= s_px, 1.0, f)


def seed_admissible(road: np.ndarray, resolution_m: float, forbidden_distance_m: float) -> np.ndarray:
    """Seed G4 steps 1-3: pixels whose whole forbidden disk is road (exact integer convolution)."""
    radius_px = math.ceil(forbidden_distance_m / resolution_m)
    disk = _disk_offsets_kernel(radius_px)
    road_u8 = road.astype(np.uint8)
    # where some pixel has its whole disk on road, "count == max" is exactly a binary erosion
    eroded = cv2.erode(road_u8, disk.astype(np.uint8), borderType=cv2.BORDER_CONSTANT, borderValue=0)
    if eroded.any() or int(disk.sum()) == 0:
        return eroded.astype(bool)
    from scipy import ndimage  # the seed's rules only (lanes and grid plans never load it: ~19 MB, 0.3 s)

    road_i = road.astype(np.int32)
    count = ndimage.correlate(road_i, disk, mode="constant", cval=0) * road_i
    top = int(count.max())
    if top == 0:
        return np.zeros(road.shape, dtype=bool)
    return count == top


def seed_safety_matrix(occupancy: np.ndarray, resolution_m: float,
                       safe_distance_m: float = 0.5, forbidden_distance_m: float = 1.0) -> np.ndarray:
    """The seed's safety matrix (0..255, 0 = not drivable), reproducing ``safe_matrix.mat`` exactly."""
    admissible = seed_admissible(occupancy != 0, resolution_m, forbidden_distance_m)
    if not admissible.any():
        return np.zeros(occupancy.shape, dtype=np.uint8)
    adm_f = admissible.astype(np.float64)
    kernel = _seed_safety_kernel(safe_distance_m, resolution_m)
    # float64 direct summation, as MATLAB's conv2 (an FFT would move values across .5 roundings)
    if kernel.size <= _CV2_DIRECT_MAX_AREA:
        conv = cv2.filter2D(adm_f, cv2.CV_64F, kernel, borderType=cv2.BORDER_CONSTANT)
    else:
        from scipy import ndimage

        conv = ndimage.correlate(adm_f, kernel, mode="constant", cval=0.0)
    safe = np.round(conv / conv.max() * 255.0 * adm_f)
    return safe.astype(np.uint8)


def _edt_m(mask: np.ndarray, resolution_m: float) -> np.ndarray:
    """Exact Euclidean distance (m, float32) from each True cell to the nearest False cell or the grid's outside."""
    padded = np.zeros((mask.shape[0] + 2, mask.shape[1] + 2), np.uint8)   # np.pad costs more than the transform
    padded[1:-1, 1:-1] = mask
    d = cv2.distanceTransform(padded, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    d = d[1:-1, 1:-1]
    d *= np.float32(resolution_m)
    return d


#: a forbidden distance within this share of a cell distance (sqrt of an integer, in cells) is decided by the
#: exact transform itself: there, its float32 rounding (which depends on the neighbourhood) picks the side
ERODE_AMBIGUITY = 1e-4


@functools.lru_cache(maxsize=16)
def _forbidden_disk(resolution_m: float, forbidden_distance_m: float) -> np.ndarray | None:
    """The cell offsets not beyond the forbidden distance; None where a cell distance lies on it (ambiguous)."""
    ratio = forbidden_distance_m / resolution_m
    nearest_sq = round(ratio * ratio)
    if abs(math.sqrt(nearest_sq) - ratio) <= ERODE_AMBIGUITY * max(ratio, 1.0):
        return None
    r = int(math.floor(ratio)) + 1
    yy, xx = np.mgrid[-r:r + 1, -r:r + 1]
    return (np.sqrt(yy * yy + xx * xx) <= ratio).astype(np.uint8)


def admissible_by_erosion(occupancy: np.ndarray, resolution_m: float, forbidden_distance_m: float) -> np.ndarray:
    """``safety_layers(...).admissible`` to the bit, by one erosion instead of a distance transform.

    Admissible = no off-road cell (nor the grid's outside) within the forbidden distance: an erosion
    of the road by the disk of those offsets. Several times faster than the exact transform on the
    small windows of lanes mode. A forbidden distance on a cell distance (:data:`ERODE_AMBIGUITY`)
    takes the transform.
    """
    return admissible_u8_by_erosion(occupancy, resolution_m, forbidden_distance_m).view(bool)


def admissible_u8_by_erosion(occupancy: np.ndarray, resolution_m: float, forbidden_distance_m: float) -> np.ndarray:
    """:func:`admissible_by_erosion` as uint8 0/1 (a layer bit as it is, no conversion)."""
    disk = _forbidden_disk(float(resolution_m), float(forbidden_distance_m))
    if disk is None:
        return safety_layers(occupancy, resolution_m, 0.0, forbidden_distance_m).admissible.view(np.uint8)
    road = (occupancy != 0).view(np.uint8)
    return cv2.erode(road, disk, borderType=cv2.BORDER_CONSTANT, borderValue=0)


def layers_from_safe(safe: np.ndarray, forbidden_distance_m: float, safe_distance_m: float) -> SafetyLayers:
    """Seed G4 step 6: ``w = 1 - safe/max(safe)``; drivable where ``safe > 0``."""
    top = float(safe.max()) if safe.size else 0.0
    weight = np.ones(safe.shape) if top == 0 else 1.0 - safe.astype(np.float64) / top
    return SafetyLayers(admissible=safe > 0, forbidden_distance_m=forbidden_distance_m,
                        safe_distance_m=safe_distance_m, safe=safe, weight=weight)


def safety_layers(occupancy: np.ndarray, resolution_m: float,
                  safe_distance_m: float, forbidden_distance_m: float) -> SafetyLayers:
    """Default safety layers from one exact distance transform (metres, no rounding of radii to pixels).

    Off-grid counts as off-road (the map edge is a border). A cell is
    admissible when its distance to the nearest off-road cell centre is greater
    than ``forbidden_distance_m``. Inside the admissible area, ``w`` falls
    linearly from 1 at its border to 0 at ``safe_distance_m`` deeper.
    """
    dist_road_m = _edt_m(occupancy != 0, resolution_m)
    admissible = dist_road_m > np.float32(forbidden_distance_m)
    return SafetyLayers(admissible=admissible, forbidden_distance_m=forbidden_distance_m,
                        safe_distance_m=safe_distance_m, road_distance_m=dist_road_m)
