"""Letterboxing: fit an image into the model input without distorting it."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

PAD_VALUE = 114


@dataclass(frozen=True)
class Letterbox:
    """How a crop was placed in the model input: input = crop * scale + pad."""

    scale: float
    pad_x: int
    pad_y: int

    def to_crop(self, boxes: np.ndarray) -> np.ndarray:
        """(N, 4) x1,y1,x2,y2 boxes from model-input pixels back to crop pixels."""
        out = boxes.astype(np.float64, copy=True)
        out[:, [0, 2]] -= self.pad_x
        out[:, [1, 3]] -= self.pad_y
        return out / self.scale


def letterbox(image: np.ndarray, width: int, height: int, centre: bool) -> tuple[np.ndarray, Letterbox]:
    """Shrink ``image`` to fit ``width`` x ``height`` where needed and pad with 114.

    An image smaller than the input is padded, not enlarged, so objects keep
    the pixel scale they have in the frame. Ultralytics centres the image;
    YOLOX pads only at the bottom and right.
    """
    h, w = image.shape[:2]
    scale = min(1.0, width / w, height / h)
    new_w, new_h = max(1, round(w * scale)), max(1, round(h * scale))
    if (new_w, new_h) != (w, h):
        image = cv2.resize(image, (new_w, new_h), interpolation=cv2.INTER_LINEAR)
    if centre:
        # Ultralytics rounds the half-pads this way so odd remainders go bottom/right.
        left = round((width - new_w) / 2 - 0.1)
        top = round((height - new_h) / 2 - 0.1)
    else:
        left = top = 0
    canvas = np.full((height, width, 3), PAD_VALUE, dtype=np.uint8)
    canvas[top : top + new_h, left : left + new_w] = image
    return canvas, Letterbox(scale=scale, pad_x=left, pad_y=top)
