"""Instance masks from Ultralytics prototypes, sampled at box resolution."""

from __future__ import annotations

import math

import cv2
import numpy as np

from perception.detector.letterbox import Letterbox
from perception.types import Box


def mask_logits(coefficients: np.ndarray, prototypes: np.ndarray) -> np.ndarray:
    """(K, Hm, Wm) mask logits: each detection's coefficients times the prototypes."""
    channels, height, width = prototypes.shape
    return (coefficients @ prototypes.reshape(channels, -1)).reshape(-1, height, width)


def box_mask(
    logits: np.ndarray,
    input_per_prototype: float,
    placement: Letterbox,
    crop_origin: tuple[int, int],
    box: Box,
) -> tuple[np.ndarray, tuple[int, int]]:
    """The mask inside ``box`` (frame pixels) as a bool crop and its top-left offset.

    The prototype logits are sampled bilinearly at every frame pixel of the
    box (frame -> crop -> letterboxed input -> prototype grid) and thresholded
    at probability 0.5, which is what Ultralytics does after upsampling, but
    without building a full-resolution mask first.
    """
    x1, y1, x2, y2 = box
    left, top = math.floor(x1), math.floor(y1)
    width, height = max(1, math.ceil(x2) - left), max(1, math.ceil(y2) - top)
    gain = placement.scale / input_per_prototype
    # Pixel centres: frame (left + u + 0.5) maps to prototype column gain*u + shift.
    shift_x = ((left + 0.5 - crop_origin[0]) * placement.scale + placement.pad_x) / input_per_prototype - 0.5
    shift_y = ((top + 0.5 - crop_origin[1]) * placement.scale + placement.pad_y) / input_per_prototype - 0.5
    to_prototype = np.array([[gain, 0.0, shift_x], [0.0, gain, shift_y]], dtype=np.float64)
    sampled = cv2.warpAffine(
        logits.astype(np.float32, copy=False),
        to_prototype,
        (width, height),
        flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
        borderMode=cv2.BORDER_REPLICATE,
    )
    return sampled > 0.0, (left, top)


def union_masks(parts: list[tuple[np.ndarray, tuple[int, int]]]) -> tuple[np.ndarray, tuple[int, int]]:
    """One bool crop covering every (mask, offset) part, set wherever any part is."""
    left = min(offset[0] for _, offset in parts)
    top = min(offset[1] for _, offset in parts)
    right = max(offset[0] + mask.shape[1] for mask, offset in parts)
    bottom = max(offset[1] + mask.shape[0] for mask, offset in parts)
    union = np.zeros((bottom - top, right - left), dtype=bool)
    for mask, (x, y) in parts:
        union[y - top : y - top + mask.shape[0], x - left : x - left + mask.shape[1]] |= mask
    return union, (left, top)
