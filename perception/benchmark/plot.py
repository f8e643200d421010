"""fps against IDF1 per tracker, drawn with OpenCV (the project has no plotting library).

The fps axis is logarithmic, since the trackers differ by orders of magnitude.
Each tracker has one colour; the marker says the resolution (a disc per first
resolution, a square for the second, a triangle for the third).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import cv2
import numpy as np

WIDTH, HEIGHT = 1100, 700
LEFT, RIGHT, TOP, BOTTOM = 90, 250, 60, 80
FONT = cv2.FONT_HERSHEY_SIMPLEX
PALETTE = [
    (180, 119, 31), (14, 127, 255), (44, 160, 44), (40, 39, 214), (189, 103, 148),
    (75, 86, 140), (194, 119, 227), (127, 127, 127), (34, 189, 188), (207, 190, 23),
]  # fmt: skip


def draw_fps_idf1_plot(
    points: Mapping[str, Mapping[str, tuple[float, float]]], path: Path | str, title: str = "fps vs IDF1"
) -> Path:
    """Write a PNG of ``{tracker: {resolution: (fps, idf1)}}``; points with NaN or fps <= 0 are left out.

    Returns the path written. Raises ValueError when no point can be drawn or the file cannot be written.
    """
    usable = {
        tracker: {res: p for res, p in by_res.items() if p[0] > 0 and math.isfinite(p[0]) and math.isfinite(p[1])}
        for tracker, by_res in points.items()
    }
    xs = [math.log10(p[0]) for by_res in usable.values() for p in by_res.values()]
    ys = [p[1] for by_res in usable.values() for p in by_res.values()]
    if not xs:
        raise ValueError("nothing to plot: no tracker has both a positive fps and an IDF1")
    resolutions = sorted({res for by_res in usable.values() for res in by_res}, key=_resolution_order)
    canvas = np.full((HEIGHT, WIDTH, 3), 255, np.uint8)
    x_lo, x_hi = math.floor(min(xs) - 0.05), math.ceil(max(xs) + 0.05)
    y_lo, y_hi = min(0.0, math.floor(min(ys) * 10) / 10), 1.0

    def to_px(log_fps: float, idf1: float) -> tuple[int, int]:
        px = LEFT + (log_fps - x_lo) / (x_hi - x_lo) * (WIDTH - LEFT - RIGHT)
        py = HEIGHT - BOTTOM - (idf1 - y_lo) / (y_hi - y_lo) * (HEIGHT - TOP - BOTTOM)
        return int(round(px)), int(round(py))

    _axes(canvas, to_px, x_lo, x_hi, y_lo, y_hi)
    cv2.putText(canvas, title, (LEFT, 35), FONT, 0.8, (0, 0, 0), 2, cv2.LINE_AA)
    for number, (tracker, by_res) in enumerate(usable.items()):
        colour = PALETTE[number % len(PALETTE)]
        for res, (fps, idf1) in by_res.items():
            _marker(canvas, to_px(math.log10(fps), idf1), resolutions.index(res), colour)
        legend_y = TOP + 20 + 24 * number
        _marker(canvas, (WIDTH - RIGHT + 30, legend_y - 5), 0, colour)
        cv2.putText(canvas, tracker, (WIDTH - RIGHT + 45, legend_y), FONT, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
    legend_y = TOP + 20 + 24 * (len(usable) + 1)
    for shape, res in enumerate(resolutions):
        _marker(canvas, (WIDTH - RIGHT + 30, legend_y - 5), shape, (0, 0, 0))
        cv2.putText(canvas, res.upper(), (WIDTH - RIGHT + 45, legend_y), FONT, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
        legend_y += 24
    out = Path(path)
    if not cv2.imwrite(str(out), canvas):
        raise ValueError(f"{out}: could not write the PNG")
    return out


def _axes(canvas: np.ndarray, to_px, x_lo: int, x_hi: int, y_lo: float, y_hi: float) -> None:
    grey, black = (215, 215, 215), (0, 0, 0)
    for decade in range(x_lo, x_hi + 1):
        for step in (1, 2, 5):
            value = math.log10(step) + decade
            if value > x_hi:
                break
            x, _ = to_px(value, y_lo)
            cv2.line(canvas, (x, TOP), (x, HEIGHT - BOTTOM), grey, 1)
            label = f"{step * 10.0**decade:g}"
            cv2.putText(canvas, label, (x - 12, HEIGHT - BOTTOM + 22), FONT, 0.45, black, 1, cv2.LINE_AA)
    ticks = np.arange(y_lo, y_hi + 1e-9, 0.1)
    for value in ticks:
        _, y = to_px(x_lo, value)
        cv2.line(canvas, (LEFT, y), (WIDTH - RIGHT, y), grey, 1)
        cv2.putText(canvas, f"{value:.1f}", (LEFT - 40, y + 5), FONT, 0.45, black, 1, cv2.LINE_AA)
    cv2.rectangle(canvas, (LEFT, TOP), (WIDTH - RIGHT, HEIGHT - BOTTOM), black, 1)
    cv2.putText(canvas, "end-to-end fps (log scale)", ((LEFT + WIDTH - RIGHT) // 2 - 110, HEIGHT - 25), FONT, 0.6,
                black, 1, cv2.LINE_AA)  # fmt: skip
    cv2.putText(canvas, "IDF1", (LEFT - 45, TOP - 15), FONT, 0.6, black, 1, cv2.LINE_AA)


def _marker(canvas: np.ndarray, centre: tuple[int, int], shape: int, colour: tuple[int, int, int]) -> None:
    x, y = centre
    if shape % 3 == 0:
        cv2.circle(canvas, (x, y), 7, colour, -1, cv2.LINE_AA)
    elif shape % 3 == 1:
        cv2.rectangle(canvas, (x - 6, y - 6), (x + 6, y + 6), colour, -1)
    else:
        triangle = np.array([[x, y - 8], [x - 7, y + 6], [x + 7, y + 6]], np.int32)
        cv2.fillPoly(canvas, [triangle], colour, cv2.LINE_AA)


def _resolution_order(resolution: str) -> tuple[int, str]:
    return ({"4k": 0, "hd": 1}.get(resolution.lower(), 2), resolution)
