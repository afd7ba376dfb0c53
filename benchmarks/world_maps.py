"""Milliseconds to build and draw maps, against baselines run in the same process.

    .venv/bin/python benchmarks/world_maps.py [--repeat N]

Rows:
- rasterising the campus drawing (1500 x 1500 cells, 19 road and mark polygons): our exact
  centre-inside-or-on-edge rule, vectorised per polygon bounding box, vs a
  matplotlib ``Path.contains_points`` over the whole image per polygon (the
  obvious vectorised alternative) and vs ``cv2.fillPoly`` (fast, but its own
  pixel rule);
- drawing a 1708 x 1708 map in the seed colours with checkpoints (`cosim show`):
  the colour lookup + OpenCV overlay vs matplotlib ``imshow`` + ``savefig``-to-
  buffer at the same pixel size;
- loading a saved grid (PNG + JSON).
"""

from __future__ import annotations

import argparse
import io
import sys
import time
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from cosim.report.map_render import colour_lut, render_map  # noqa: E402
from cosim.world import OccupancyGrid  # noqa: E402
from cosim.world.drawn import MARK_CLASSES, load_drawing, rasterise_drawing  # noqa: E402


def best_ms(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * min(times)


def raster_matplotlib(drawing) -> np.ndarray:
    from matplotlib.path import Path as MplPath

    h, w = drawing.height_px, drawing.width_px
    cols, rows = np.meshgrid(np.arange(w, dtype=float), np.arange(h, dtype=float))
    pts = np.stack([cols.ravel(), rows.ravel()], axis=-1)
    codes = np.zeros(h * w, dtype=np.uint8)
    for p in drawing.roads:
        codes[MplPath(p.points_px).contains_points(pts)] = 1
    road = codes != 0
    for kind, code in MARK_CLASSES:
        for p in drawing.polygons(kind):
            codes[MplPath(p.points_px).contains_points(pts) & road] = code
    return codes.reshape(h, w)


def raster_cv2(drawing) -> np.ndarray:
    codes = np.zeros((drawing.height_px, drawing.width_px), dtype=np.uint8)
    for p in drawing.roads:
        cv2.fillPoly(codes, [np.round(p.points_px * 16).astype(np.int32)], 1, shift=4)
    road = codes != 0
    for kind, code in MARK_CLASSES:
        for p in drawing.polygons(kind):
            m = np.zeros_like(codes)
            cv2.fillPoly(m, [np.round(p.points_px * 16).astype(np.int32)], 1, shift=4)
            codes[(m != 0) & road] = code
    return codes


def render_matplotlib(grid: OccupancyGrid, cps: np.ndarray) -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    h, w = grid.shape
    fig = plt.figure(figsize=(w / 100, h / 100), dpi=100)
    ax = fig.add_axes([0, 0, 1, 1])
    x0, y0, x1, y1 = grid.bounds_xy_m
    ax.imshow(colour_lut()[grid.codes], extent=(x0, x1, y0, y1), interpolation="nearest")
    ax.plot(cps[:, 0], cps[:, 1], "wD")
    ax.axis("off")
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return buf.getvalue()


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    drawing = load_drawing(ROOT / "maps" / "campus")
    ours = rasterise_drawing(drawing).codes
    mpl = raster_matplotlib(drawing)
    cvc = raster_cv2(drawing)
    t_ours = best_ms(lambda: rasterise_drawing(drawing), args.repeat)
    t_mpl = best_ms(lambda: raster_matplotlib(drawing), args.repeat)
    t_cv = best_ms(lambda: raster_cv2(drawing), args.repeat)
    print(f"rasterise campus 1500x1500, {sum(len(drawing.polygons(k)) for k in ('roads',) + tuple(c for c, _ in MARK_CLASSES))} polygons:")
    print(f"  ours (exact rule)          {t_ours:8.1f} ms")
    print(f"  matplotlib contains_points {t_mpl:8.1f} ms  ({t_mpl / t_ours:.1f}x ours); cells differing from ours: "
          f"{int(np.count_nonzero(mpl != ours))}")
    print(f"  cv2.fillPoly               {t_cv:8.1f} ms  ({t_cv / t_ours:.2f}x ours); cells differing from ours: "
          f"{int(np.count_nonzero(cvc != ours))}")

    big = OccupancyGrid(codes=np.kron(ours[:854, :854], np.ones((2, 2), np.uint8)), resolution_m=0.1763,
                        origin_xy_m=(0.0, 301.0))
    cps = big.cell_to_world(np.array([[100, 100], [800, 900], [1600, 1500]]))
    t_show = best_ms(lambda: cv2.imencode(".png", render_map(big, cps, 0.0, 90.0)), args.repeat)
    t_mshow = best_ms(lambda: render_matplotlib(big, cps), args.repeat)
    print("draw + PNG-encode a 1708x1708 map with 3 checkpoints:")
    print(f"  ours (LUT + OpenCV)        {t_show:8.1f} ms")
    print(f"  matplotlib imshow+savefig  {t_mshow:8.1f} ms  ({t_mshow / t_show:.1f}x ours)")
    t_load = best_ms(lambda: OccupancyGrid.load(ROOT / "maps" / "campus"), args.repeat)
    print(f"load maps/campus (grid.png + zones.png + grid.json): {t_load:.1f} ms")


if __name__ == "__main__":
    main()
