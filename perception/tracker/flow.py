"""Pyramidal Lucas-Kanade with a forward-backward check, on crops around the tracks.

Building a full 4K pyramid costs about 30 ms per call; a crop around a few
animals about 2 ms. Overlapping crops are merged so each pixel is processed
once per frame.

Two safeguards matter for small, striped animals (zebras seen from 60 m):
- at pyramid levels where the LK window is larger than the animal, the window
  sees mostly the static ground and drags the estimate to zero motion, so
  each track uses only the levels at which the window still fits the animal
  (``lk_fit_levels``; ``lk_max_level`` stays the upper bound);
- stripes repeat every few pixels, so LK started from zero motion locks onto
  the stripe one period off; it starts instead from the animal's expected
  motion (``motions``), which ``match_motion`` initialises from the whole
  animal's masked appearance.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from perception.tracker.config import TrackerConfig

Rect = tuple[int, int, int, int]


def pyramid_levels(box: tuple[float, float, float, float], config: TrackerConfig) -> int:
    """The deepest pyramid level whose LK window still fits across the animal (its shorter side)."""
    if not config.lk_fit_levels:
        return config.lk_max_level
    size = max(min(box[2] - box[0], box[3] - box[1]), 1.0)
    fitting = int(math.floor(math.log2(max(size / config.lk_window, 1.0))))
    return max(0, min(config.lk_max_level, fitting))


def window_size(across: float, config: TrackerConfig) -> int:
    """The LK window for an animal ``across`` pixels wide: ``lk_window``, or the animal and a pixel each side.

    A 5 px wide zebra seen from 400 m in a 21 px window is mostly ground, which holds its points still while
    it walks; the window that fits it follows it (odd, and at least 5, the smallest LK solves well).
    """
    if not config.lk_fit_levels:
        return config.lk_window
    return max(5, min(config.lk_window, (int(math.ceil(max(across, 1.0))) + 2) | 1))


def lk_velocity_trust(across: float, lk_window: int) -> float:
    """How far an animal ``across`` pixels wide may trust LK's median motion as its own: 0 up to ``lk_window``
    wide, rising linearly to 1 at twice that.

    Narrower than the window, LK runs on a window fitted to the animal (see window_size), whose texture is
    mostly the animal's outline against the ground: on a low-contrast 10 px elephant the points hold to the
    ground, and each frame's median would wear down the motion its detections measured.
    """
    return min(1.0, max(0.0, across / lk_window - 1.0))


def _flow(
    prev: np.ndarray,
    cur: np.ndarray,
    points: np.ndarray,
    guess: np.ndarray,
    setting: tuple[int, int],
    config: TrackerConfig,
) -> tuple[np.ndarray, np.ndarray]:
    """Forward LK from ``points + guess`` plus the backward check; returns new points and a keep mask.

    ``setting`` is (deepest pyramid level, window size).
    """
    level, window = setting
    params = {
        "winSize": (window, window),
        "maxLevel": level,
        "criteria": (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, config.lk_max_iterations, config.lk_epsilon),
        "flags": cv2.OPTFLOW_USE_INITIAL_FLOW,
    }
    start = points.reshape(-1, 1, 2).astype(np.float32)
    initial = (points + guess).reshape(-1, 1, 2).astype(np.float32)
    moved, status, _ = cv2.calcOpticalFlowPyrLK(prev, cur, start, initial, **params)
    back_start = (moved.reshape(-1, 2) - guess).reshape(-1, 1, 2).astype(np.float32)
    back, back_status, _ = cv2.calcOpticalFlowPyrLK(cur, prev, moved, back_start, **params)
    moved = moved.reshape(-1, 2)
    error = np.linalg.norm(back.reshape(-1, 2) - points.reshape(-1, 2), axis=1)
    keep = (
        (status.ravel() == 1)
        & (back_status.ravel() == 1)
        & np.isfinite(moved).all(axis=1)
        & (error <= config.lk_fb_max_error_px)
    )
    return moved, keep


def _merge(rects: list[Rect]) -> list[tuple[Rect, list[int]]]:
    """Union overlapping rectangles until none overlap; each keeps the indices it absorbed."""
    groups = [(rect, [i]) for i, rect in enumerate(rects)]
    merged = True
    while merged:
        merged = False
        out: list[tuple[Rect, list[int]]] = []
        for rect, members in groups:
            for k, (other, other_members) in enumerate(out):
                if rect[0] < other[2] and other[0] < rect[2] and rect[1] < other[3] and other[1] < rect[3]:
                    union = (
                        min(rect[0], other[0]),
                        min(rect[1], other[1]),
                        max(rect[2], other[2]),
                        max(rect[3], other[3]),
                    )
                    out[k] = (union, other_members + members)
                    merged = True
                    break
            else:
                out.append((rect, members))
        groups = out
    return groups


def track_points(
    prev_gray: np.ndarray,
    gray: np.ndarray,
    point_sets: list[np.ndarray],
    config: TrackerConfig,
    motions: list[np.ndarray] | None = None,
    settings: list[tuple[int, int]] | None = None,
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Move each (K, 2) point set from ``prev_gray`` to ``gray``; returns (moved points, keep mask) per set.

    ``motions`` gives each set's expected (dx, dy), LK's starting point (zero without it);
    ``settings`` each set's (deepest pyramid level, window size) (``lk_max_level`` and ``lk_window`` without it).
    """
    results: list[tuple[np.ndarray, np.ndarray]] = [
        (np.zeros((0, 2), np.float32), np.zeros(0, bool)) for _ in point_sets
    ]
    live = [i for i, pts in enumerate(point_sets) if len(pts)]
    if not live:
        return results
    guesses = {
        i: np.broadcast_to(np.zeros(2) if motions is None else np.asarray(motions[i], np.float32), point_sets[i].shape)
        for i in live
    }
    chosen = {i: (config.lk_max_level, config.lk_window) if settings is None else tuple(settings[i]) for i in live}
    for setting in sorted(set(chosen.values())):
        members = [i for i in live if chosen[i] == setting]
        if config.lk_use_crops:
            batches = _crops(gray.shape[:2], point_sets, guesses, members, config.lk_crop_margin_px)
        else:
            batches = [((0, 0, gray.shape[1], gray.shape[0]), members)]
        for (x0, y0, x1, y1), sets in batches:
            offset = np.array([x0, y0], dtype=np.float32)
            stacked = np.concatenate([point_sets[i] for i in sets]).astype(np.float32) - offset
            guess = np.concatenate([guesses[i] for i in sets]).astype(np.float32)
            # OpenCV reads a crop in place through its row stride: no copy.
            moved, keep = _flow(prev_gray[y0:y1, x0:x1], gray[y0:y1, x0:x1], stacked, guess, setting, config)
            _split(results, sets, point_sets, moved + offset, keep, config.lk_max_deviation_px)
    return results


def _crops(shape, point_sets, guesses, members: list[int], margin: int) -> list[tuple[Rect, list[int]]]:
    height, width = shape
    rects = []
    for i in members:
        pts = np.concatenate([point_sets[i], point_sets[i] + guesses[i]])
        x0 = int(np.floor(pts[:, 0].min())) - margin
        y0 = int(np.floor(pts[:, 1].min())) - margin
        x1 = int(np.ceil(pts[:, 0].max())) + margin + 1
        y1 = int(np.ceil(pts[:, 1].max())) + margin + 1
        rects.append((max(x0, 0), max(y0, 0), min(x1, width), min(y1, height)))
    return [(rect, [members[k] for k in absorbed]) for rect, absorbed in _merge(rects)]


def _split(results, indices, point_sets, moved, keep, max_deviation: float) -> None:
    start = 0
    for i in indices:
        n = len(point_sets[i])
        points, ok = moved[start : start + n].astype(np.float32), keep[start : start + n].copy()
        if ok.sum() >= 3:
            # Repetitive texture lets single points lock one period off and still pass the
            # forward-backward check; the animal moves as one, so its median motion outvotes them.
            shift = points - point_sets[i]
            median = np.median(shift[ok], axis=0)
            ok &= np.linalg.norm(shift - median, axis=1) <= max_deviation
        results[i] = (points, ok)
        start += n


def match_motion(
    prev_gray: np.ndarray,
    gray: np.ndarray,
    mask: np.ndarray,
    offset: tuple[int, int],
    search: int,
    guess: np.ndarray | None = None,
) -> np.ndarray | None:
    """The (dx, dy) that best moves the animal's masked appearance from ``prev_gray`` onto ``gray``.

    The search spans ``search`` pixels around ``guess`` (the camera's motion there; none without it).
    Matching the whole animal, outline included, is not fooled by its stripes the way a
    21-pixel LK window is. Returns None when the animal is too close to the frame edge to match.
    """
    height, width = gray.shape[:2]
    ox, oy = offset
    h, w = mask.shape
    if ox < 0 or oy < 0 or ox + w > width or oy + h > height or not mask.any():
        return None
    gx, gy = (0, 0) if guess is None else (int(round(float(guess[0]))), int(round(float(guess[1]))))
    x0, y0 = max(ox + gx - search, 0), max(oy + gy - search, 0)
    x1, y1 = min(ox + gx + w + search, width), min(oy + gy + h + search, height)
    template = prev_gray[oy : oy + h, ox : ox + w]
    area = gray[y0:y1, x0:x1]
    if area.shape[0] < h or area.shape[1] < w:
        return None
    cost = cv2.matchTemplate(area, template, cv2.TM_SQDIFF, mask=mask.astype(np.uint8))
    _, _, (bx, by), _ = cv2.minMaxLoc(cost)
    return np.array([bx + x0 - ox, by + y0 - oy], dtype=np.float64)
