"""Pyramidal Lucas-Kanade with a forward-backward check, on crops around the tracks.

Building a full 4K pyramid costs about 30 ms per call; a crop around a few
animals about 2 ms. Overlapping crops are merged so each pixel is processed
once per frame.
"""

from __future__ import annotations

import cv2
import numpy as np

from perception.tracker.config import TrackerConfig

Rect = tuple[int, int, int, int]


def _lk_params(config: TrackerConfig) -> dict:
    return {
        "winSize": (config.lk_window, config.lk_window),
        "maxLevel": config.lk_max_level,
        "criteria": (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, config.lk_max_iterations, config.lk_epsilon),
    }


def _flow(
    prev: np.ndarray, cur: np.ndarray, points: np.ndarray, guess: np.ndarray, config: TrackerConfig
) -> tuple[np.ndarray, np.ndarray]:
    """Forward LK from ``points + guess`` plus the backward check; returns new points and a keep mask."""
    params = _lk_params(config)
    start = points.reshape(-1, 1, 2).astype(np.float32)
    initial = (points + guess).reshape(-1, 1, 2).astype(np.float32)
    flags = cv2.OPTFLOW_USE_INITIAL_FLOW
    moved, status, _ = cv2.calcOpticalFlowPyrLK(prev, cur, start, initial.copy(), flags=flags, **params)
    back, back_status, _ = cv2.calcOpticalFlowPyrLK(
        cur, prev, moved, (moved.reshape(-1, 2) - guess).reshape(-1, 1, 2).astype(np.float32), flags=flags, **params
    )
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
                    union = (min(rect[0], other[0]), min(rect[1], other[1]), max(rect[2], other[2]), max(rect[3], other[3]))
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
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Move each (K, 2) point set from ``prev_gray`` to ``gray``; returns (moved points, keep mask) per set.

    ``motions`` gives each set's expected (dx, dy), LK's starting guess; zero without it.
    """
    results: list[tuple[np.ndarray, np.ndarray]] = [
        (np.zeros((0, 2), np.float32), np.zeros(0, bool)) for _ in point_sets
    ]
    live = [i for i, pts in enumerate(point_sets) if len(pts)]
    if not live:
        return results
    guesses = [
        np.broadcast_to(np.zeros(2) if motions is None else np.asarray(motions[i], np.float32), point_sets[i].shape)
        for i in range(len(point_sets))
    ]
    height, width = gray.shape[:2]
    if not config.lk_use_crops:
        stacked = np.concatenate([point_sets[i] for i in live]).astype(np.float32)
        guess = np.concatenate([guesses[i] for i in live]).astype(np.float32)
        moved, keep = _flow(prev_gray, gray, stacked, guess, config)
        _split(results, live, point_sets, moved, keep, config.lk_max_deviation_px)
        return results
    margin = config.lk_crop_margin_px
    rects = []
    for i in live:
        pts = np.concatenate([point_sets[i], point_sets[i] + guesses[i]])
        x0 = int(np.floor(pts[:, 0].min())) - margin
        y0 = int(np.floor(pts[:, 1].min())) - margin
        x1 = int(np.ceil(pts[:, 0].max())) + margin + 1
        y1 = int(np.ceil(pts[:, 1].max())) + margin + 1
        rects.append((max(x0, 0), max(y0, 0), min(x1, width), min(y1, height)))
    for (x0, y0, x1, y1), members in _merge(rects):
        sets = [live[m] for m in members]
        offset = np.array([x0, y0], dtype=np.float32)
        stacked = np.concatenate([point_sets[i] for i in sets]).astype(np.float32) - offset
        guess = np.concatenate([guesses[i] for i in sets]).astype(np.float32)
        moved, keep = _flow(
            np.ascontiguousarray(prev_gray[y0:y1, x0:x1]), np.ascontiguousarray(gray[y0:y1, x0:x1]), stacked, guess, config
        )
        _split(results, sets, point_sets, moved + offset, keep, config.lk_max_deviation_px)
    return results


def _split(results, indices, point_sets, moved, keep, max_deviation: float) -> None:
    start = 0
    for i in indices:
        n = len(point_sets[i])
        points, ok = moved[start : start + n].astype(np.float32), keep[start : start + n].copy()
        if ok.sum() >= 3:
            # Stripes and other repetitive texture let single points lock one period off, and the
            # forward-backward check passes them; the animal moves as one, so its median motion outvotes them.
            shift = points - point_sets[i]
            median = np.median(shift[ok], axis=0)
            ok &= np.linalg.norm(shift - median, axis=1) <= max_deviation
        results[i] = (points, ok)
        start += n
