"""Reading images and checking frames before they reach a model."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from perception.detector.errors import ImageError

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".webp")


def read_image(path: Path | str) -> np.ndarray:
    """The image at ``path`` as a BGR uint8 array, as OpenCV decodes it."""
    path = Path(path)
    if not path.is_file():
        raise ImageError(f"{path}: image file not found")
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise ImageError(f"{path}: cannot decode the file as an image")
    return image


def check_frame(frame: np.ndarray) -> np.ndarray:
    """``frame`` if it is an HxWx3 uint8 BGR array, else a DetectorError naming its shape."""
    if not isinstance(frame, np.ndarray) or frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8:
        shape = getattr(frame, "shape", None)
        dtype = getattr(frame, "dtype", type(frame).__name__)
        raise ImageError(f"frame must be an HxWx3 uint8 BGR array, got {dtype} {shape}")
    if frame.shape[0] == 0 or frame.shape[1] == 0:
        raise ImageError(f"frame is empty: {frame.shape}")
    return frame
