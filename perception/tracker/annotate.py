"""Drawing tracks, their points and the probed windows onto a frame: the one annotator of every video written.

Confirmed tracks are green with a thick box, tentative ones orange with a thin box and a ``?``. Each box is
labelled with its id, species and score on a filled background, placed above, below, right or left of the box,
whichever is free of the labels already placed: at HD a herd in file would otherwise print its labels over one
another. A corner legend gives the frame number, the time and the windows detected on the frame.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from perception.types import Track, Window, WindowKind

CONFIDENT = (60, 220, 60)
TENTATIVE = (0, 165, 255)
WINDOW = (255, 160, 40)
LABEL_TEXT = (255, 255, 255)
LABEL_BACKGROUND = (30, 30, 30)
FONT = cv2.FONT_HERSHEY_SIMPLEX

Rect = tuple[int, int, int, int]


def annotate(
    frame: np.ndarray,
    tracks: Sequence[Track],
    windows: Sequence[Window],
    scale: float = 1.0,
    frame_number: int | None = None,
    time_s: float | None = None,
) -> np.ndarray:
    """A copy of ``frame`` resized by ``scale`` with the windows, the tracks, their labels and the legend drawn."""
    image = frame if scale == 1.0 else cv2.resize(frame, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    image = np.ascontiguousarray(image).copy()
    unit = max(image.shape[:2]) / 1920
    thick = max(1, round(2 * unit))
    font_scale = font_scale_for(image.shape[:2])
    for window in windows:
        x1, y1, x2, y2 = (int(round(v * scale)) for v in window.box)
        if window.kind is WindowKind.FULL:
            x2, y2 = x2 - 1, y2 - 1
        cv2.rectangle(image, (x1, y1), (x2, y2), WINDOW, thick)
    ordered = sorted(tracks, key=lambda t: (not t.confident, t.box[1], t.box[0]))
    for track in ordered:
        colour = CONFIDENT if track.confident else TENTATIVE
        box = tuple(int(round(v * scale)) for v in track.box)
        cv2.rectangle(image, box[:2], box[2:], colour, thick if track.confident else max(1, thick // 2))
        for x, y in track.points:
            cv2.circle(image, (int(round(x * scale)), int(round(y * scale))), thick + 1, colour, -1)
    legend = _legend_lines(windows, frame_number, time_s)
    legend_rect = _legend(image, legend, font_scale)
    for track, rect, text in label_layout(ordered, scale, image.shape[:2], font_scale, [legend_rect]):
        _label(image, rect, text, font_scale, CONFIDENT if track.confident else TENTATIVE)
    return image


def label_layout(
    tracks: Sequence[Track], scale: float, shape: tuple[int, int], font_scale: float, taken: Sequence[Rect] = ()
) -> list[tuple[Track, Rect, str]]:
    """Each track's label text and where it goes on an image of ``shape``, clear of ``taken`` and of each other."""
    placed = list(taken)
    out = []
    for track in tracks:
        box = tuple(int(round(v * scale)) for v in track.box)
        text = f"{track.track_id}{'' if track.confident else '?'} {track.class_name} {track.score:.2f}"
        rect = place_label(box, _text_size(text, font_scale), placed, shape)
        placed.append(rect)
        out.append((track, rect, text))
    return out


def font_scale_for(shape: tuple[int, int]) -> float:
    return 0.5 * max(max(shape) / 1920, 0.6)


def place_label(box: Rect, size: tuple[int, int], placed: Sequence[Rect], shape: tuple[int, int]) -> Rect:
    """Where a ``size`` (w, h) label of ``box`` goes: the first free spot beside the box, else the nearest above."""
    w, h = size
    x1, y1, x2, y2 = box
    height, width = shape
    candidates = [(x1, y1 - h), (x1, y2), (x2 + 2, y1), (x1 - w - 2, y1)]
    candidates += [(x1, y1 - h * (k + 2)) for k in range(12)] + [(x1, y2 + h * (k + 1)) for k in range(12)]
    first = None
    for cx, cy in candidates:
        rect = (min(max(cx, 0), width - w), min(max(cy, 0), height - h), 0, 0)
        rect = (rect[0], rect[1], rect[0] + w, rect[1] + h)
        first = first or rect
        if not any(_overlap(rect, other) for other in placed):
            return rect
    return first


def _overlap(a: Rect, b: Rect) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def _text_size(text: str, font_scale: float) -> tuple[int, int]:
    (w, h), base = cv2.getTextSize(text, FONT, font_scale, 1)
    return w + 6, h + base + 4


def _label(image: np.ndarray, rect: Rect, text: str, font_scale: float, colour) -> None:
    x1, y1, x2, y2 = rect
    cv2.rectangle(image, (x1, y1), (x2, y2), LABEL_BACKGROUND, -1)
    cv2.rectangle(image, (x1, y1), (x2, y2), colour, 1)
    _, base = cv2.getTextSize(text, FONT, font_scale, 1)
    cv2.putText(image, text, (x1 + 3, y2 - base - 1), FONT, font_scale, LABEL_TEXT, 1, cv2.LINE_AA)


def _legend_lines(windows: Sequence[Window], frame_number: int | None, time_s: float | None) -> list[tuple[str, tuple]]:
    lines = []
    stamp = [
        f"frame {frame_number}" if frame_number is not None else "",
        f"{time_s:.2f} s" if time_s is not None else "",
    ]
    if any(stamp):
        lines.append(("  ".join(p for p in stamp if p), LABEL_TEXT))
    lines += [("confirmed", CONFIDENT), ("tentative ?", TENTATIVE)]
    listed = ", ".join(f"{w.kind.value} {w.x},{w.y} {w.width}x{w.height}" for w in windows[:4])
    more = f" +{len(windows) - 4}" if len(windows) > 4 else ""
    lines.append((f"windows {len(windows)}: {listed}{more}" if windows else "windows: none", WINDOW))
    return lines


def _legend(image: np.ndarray, lines: list[tuple[str, tuple]], font_scale: float) -> Rect:
    """The legend in the top-left corner, on a darkened background; returns the rectangle it covers."""
    sizes = [_text_size(text, font_scale) for text, _ in lines]
    width = max(w for w, _ in sizes) + 6
    line_h = max(h for _, h in sizes)
    height = line_h * len(lines) + 6
    corner = image[0:height, 0:width]
    corner[:] = (corner * 0.35).astype(image.dtype)
    for k, (text, colour) in enumerate(lines):
        cv2.putText(image, text, (6, line_h * (k + 1)), FONT, font_scale, colour, 1, cv2.LINE_AA)
    return (0, 0, width, height)
