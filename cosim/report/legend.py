"""One legend of the occupancy colours, for every map picture: matplotlib handles for the plots,
and a drawn panel for the OpenCV images (`cosim show`, the animation)."""

from __future__ import annotations

from typing import Iterable

import cv2
import numpy as np

from cosim.world.codes import CODE_COLOURS_RGB, CODE_LABELS


def legend_entries(codes_present: Iterable[int] | None = None) -> list[tuple[str, tuple[int, int, int]]]:
    """(label, RGB) per occupancy code, in code order; only ``codes_present`` when given."""
    keep = None if codes_present is None else {int(c) for c in codes_present}
    return [(CODE_LABELS[c], CODE_COLOURS_RGB[c]) for c in sorted(CODE_COLOURS_RGB)
            if keep is None or int(c) in keep]


def codes_in(codes: np.ndarray) -> list[int]:
    """The known occupancy codes that occur in a grid (or a window of one)."""
    present = np.flatnonzero(np.bincount(np.asarray(codes, dtype=np.uint8).ravel(), minlength=256))
    return [int(c) for c in present if int(c) in CODE_COLOURS_RGB]


def occupancy_handles(codes_present: Iterable[int] | None = None) -> list:
    """matplotlib patches for ``ax.legend(handles=...)``; each has a black rim so black and white show."""
    from matplotlib.patches import Patch
    return [Patch(facecolor=np.asarray(rgb) / 255.0, edgecolor="black", linewidth=0.6, label=label)
            for label, rgb in legend_entries(codes_present)]


def add_occupancy_legend(ax, codes_present: Iterable[int] | None = None, loc: str = "lower right",
                         fontsize: float = 7, title: str = "map", bbox_to_anchor=None, ncol: int = 1) -> None:
    """A second legend of the occupancy colours on ``ax``, kept beside any legend already there
    (``bbox_to_anchor`` places it outside the axes, as matplotlib's legend does)."""
    previous = ax.get_legend()
    ax.legend(handles=occupancy_handles(codes_present), loc=loc, fontsize=fontsize, title=title,
              title_fontsize=fontsize, framealpha=0.85, bbox_to_anchor=bbox_to_anchor, ncol=ncol)
    if previous is not None:
        ax.add_artist(previous)


def draw_occupancy_legend(img: np.ndarray, codes_present: Iterable[int] | None = None,
                          corner: str = "top-right", scale: float | None = None) -> tuple[int, int, int, int]:
    """Draw the legend panel into an RGB image in place; returns its box (x0, y0, x1, y1) in pixels."""
    entries = legend_entries(codes_present)
    h, w = img.shape[:2]
    scale = max(0.4, max(h, w) / 1800) if scale is None else scale
    th = max(1, int(round(scale * 1.4)))
    box = int(round(18 * scale / 0.5))
    pad = box // 2
    text_w = max(cv2.getTextSize(label, cv2.FONT_HERSHEY_SIMPLEX, scale, th)[0][0] for label, _ in entries)
    panel_w = pad * 3 + box + text_w
    panel_h = pad + len(entries) * (box + pad)
    margin = max(8, max(h, w) // 80)
    x0 = w - panel_w - margin if corner.endswith("right") else margin
    y0 = margin if corner.startswith("top") else h - panel_h - margin
    x1, y1 = x0 + panel_w, y0 + panel_h
    overlay = img.copy()
    cv2.rectangle(overlay, (x0, y0), (x1, y1), (40, 40, 40), -1)
    cv2.addWeighted(overlay, 0.8, img, 0.2, 0, dst=img)
    cv2.rectangle(img, (x0, y0), (x1, y1), (220, 220, 220), 1)
    for i, (label, rgb) in enumerate(entries):
        by = y0 + pad + i * (box + pad)
        cv2.rectangle(img, (x0 + pad, by), (x0 + pad + box, by + box), tuple(int(v) for v in rgb), -1)
        cv2.rectangle(img, (x0 + pad, by), (x0 + pad + box, by + box), (200, 200, 200), 1)
        cv2.putText(img, label, (x0 + 2 * pad + box, by + box - max(2, box // 5)), cv2.FONT_HERSHEY_SIMPLEX,
                    scale, (255, 255, 255), th, cv2.LINE_AA)
    return x0, y0, x1, y1
