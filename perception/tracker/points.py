"""Harris point selection inside an animal's mask."""

from __future__ import annotations

import math
from dataclasses import replace

import cv2
import numpy as np

from perception.tracker.config import TrackerConfig
from perception.tracker.shape import width_across
from perception.types import Detection

_MIN_CONTRAST = 12.0  # grey levels: below this a pixel is not told from the ground
_MIN_ANIMAL_SHARE = 0.15  # of a box: less than this unlike the ground, and the whole box is kept


def to_gray(frame: np.ndarray) -> np.ndarray:
    """8-bit grey image of a BGR, BGRA or already grey frame (frames are BGR, as OpenCV and PyAV give them)."""
    if frame.ndim == 2:
        gray = frame
    elif frame.shape[2] == 1:
        gray = frame[:, :, 0]
    elif frame.shape[2] == 4:
        gray = cv2.cvtColor(frame, cv2.COLOR_BGRA2GRAY)
    else:
        gray = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
    if gray.dtype != np.uint8:
        gray = cv2.normalize(gray, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)
    return np.ascontiguousarray(gray)


def detection_mask(detection: Detection, frame_shape: tuple[int, int]) -> tuple[np.ndarray, int, int]:
    """The detection's mask clipped to the frame, with its (x, y) origin; the box when it has none."""
    height, width = frame_shape
    if detection.mask is not None:
        ox, oy = detection.mask_offset
        mask = detection.mask
    else:
        x1, y1, x2, y2 = detection.box
        ox, oy = int(np.floor(x1)), int(np.floor(y1))
        mask = np.ones((max(1, int(np.ceil(y2)) - oy), max(1, int(np.ceil(x2)) - ox)), dtype=bool)
    x0, y0 = max(ox, 0), max(oy, 0)
    x1c, y1c = min(ox + mask.shape[1], width), min(oy + mask.shape[0], height)
    if x1c <= x0 or y1c <= y0:
        return np.zeros((0, 0), dtype=bool), x0, y0
    return mask[y0 - oy : y1c - oy, x0 - ox : x1c - ox], x0, y0


def select_points(
    gray: np.ndarray,
    detection: Detection,
    count: int,
    config: TrackerConfig,
    existing: np.ndarray | None = None,
) -> np.ndarray:
    """Up to ``count`` Harris corners inside the eroded mask, strongest first, as (K, 2) frame points.

    Ranking by response (not sampling) keeps runs reproducible. When the eroded
    mask is empty the plain mask is used; when no corner qualifies the mask
    centroid is returned, so every animal gets at least one point. Points
    closer than ``point_min_distance_px`` to ``existing`` ones are skipped.
    """
    empty = np.zeros((0, 2), dtype=np.float32)
    if count <= 0:
        return empty
    mask, ox, oy = detection_mask(detection, gray.shape[:2])
    if mask.size == 0 or not mask.any():
        return empty
    region = mask.astype(np.uint8)
    # The margin keeps points off the outline, where LK sees the ground; on an animal a few pixels wide it
    # shrinks with it (a quarter of its width), so the points stay inside rather than fill the mask.
    erosion = min(config.point_mask_erosion_px, int(width_across(detection)) // 4)
    if erosion > 0:
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * erosion + 1, 2 * erosion + 1))
        eroded = cv2.erode(region, kernel, borderType=cv2.BORDER_CONSTANT, borderValue=0)
        if eroded.any():
            region = eroded
    crop = gray[oy : oy + mask.shape[0], ox : ox + mask.shape[1]].astype(np.float32)
    response = cv2.cornerHarris(crop, config.harris_block_size, 3, config.harris_k)
    response[region == 0] = -np.inf
    strongest = float(response.max())
    taken = [] if existing is None else [tuple(p) for p in np.asarray(existing, dtype=np.float32).reshape(-1, 2)]
    chosen: list[tuple[float, float]] = []
    if np.isfinite(strongest) and strongest > 0:
        rows, cols = np.nonzero(response >= max(config.harris_quality * strongest, np.finfo(np.float32).tiny))
        order = np.lexsort((cols, rows, -response[rows, cols]))
        spacing2 = config.point_min_distance_px**2
        for row, col in zip(rows[order], cols[order]):
            point = (float(col + ox), float(row + oy))
            if all((point[0] - q[0]) ** 2 + (point[1] - q[1]) ** 2 >= spacing2 for q in taken):
                chosen.append(point)
                taken.append(point)
                if len(chosen) == count:
                    break
    if not chosen and not taken:
        chosen.append(_centroid(region, ox, oy))
    return np.asarray(chosen, dtype=np.float32).reshape(-1, 2)


def with_estimated_mask(gray: np.ndarray, detection: Detection, narrower_than: float = math.inf) -> Detection:
    """``detection`` with a mask of the pixels in its box unlike the ground around it, where it has none and
    its box is narrower than ``narrower_than`` pixels.

    A mask that fills its whole box (a ground truth's rectangles) says no more than the box, and counts as none.
    """
    if detection.mask is not None and not detection.mask.all():
        return detection
    x1, y1, x2, y2 = detection.box
    if min(x2 - x1, y2 - y1) >= narrower_than:
        return detection
    box, ox, oy = detection_mask(detection, gray.shape[:2])
    if box.size == 0:
        return detection
    return replace(detection, mask=np.ascontiguousarray(_unlike_surroundings(gray, box, ox, oy)), mask_offset=(ox, oy))


def _unlike_surroundings(gray: np.ndarray, box: np.ndarray, ox: int, oy: int) -> np.ndarray:
    """The pixels of a maskless detection's ``box`` (a filled crop at ``ox, oy``) unlike the ground around it.

    A box holds ground beside the animal, most of it where the animal lies diagonal. Ground points move
    with the ground, not the animal, and drag the box off it. The ring just outside the box is taken as
    the ground: a pixel differing from the ring's median by more than three robust deviations (and a
    small floor) is the animal's. Where too little of the box passes, the whole box is kept.
    """
    height, width = box.shape
    band = max(2, min(height, width) // 4)
    x0, y0 = max(ox - band, 0), max(oy - band, 0)
    x1, y1 = min(ox + width + band, gray.shape[1]), min(oy + height + band, gray.shape[0])
    around = gray[y0:y1, x0:x1].astype(np.float32)
    outside = np.ones(around.shape, dtype=bool)
    outside[oy - y0 : oy - y0 + height, ox - x0 : ox - x0 + width] = False
    ring = around[outside]
    if ring.size < 8:
        return box
    centre = float(np.median(ring))
    spread = 1.4826 * float(np.median(np.abs(ring - centre)))
    inside = gray[oy : oy + height, ox : ox + width].astype(np.float32)
    animal = (np.abs(inside - centre) > max(3.0 * spread, _MIN_CONTRAST)).astype(np.uint8)
    # Stripes and patches unlike the ground, closed into one solid body (its holes filled, the largest piece
    # kept), as a segmentation mask would give it: thin legs then erode away with the outline.
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * (band // 2) + 1, 2 * (band // 2) + 1))
    animal = cv2.morphologyEx(animal, cv2.MORPH_CLOSE, kernel)
    count, labels, stats, _ = cv2.connectedComponentsWithStats(animal, connectivity=8)
    if count < 2:
        return box
    body = (labels == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))).astype(np.uint8)
    flood = np.pad(body, 1)
    cv2.floodFill(flood, None, (0, 0), 1)
    body = body | (1 - flood[1:-1, 1:-1])
    return body.astype(bool) if body.sum() >= max(_MIN_ANIMAL_SHARE * box.size, 3) else box


def _centroid(region: np.ndarray, ox: int, oy: int) -> tuple[float, float]:
    """The region pixel nearest the region's centroid (a concave mask's centroid may lie outside it)."""
    rows, cols = np.nonzero(region)
    cy, cx = rows.mean(), cols.mean()
    nearest = int(np.argmin((rows - cy) ** 2 + (cols - cx) ** 2))
    return float(cols[nearest] + ox), float(rows[nearest] + oy)
