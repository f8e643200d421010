"""Small synthetic scenes for tracker tests: textured ellipses moving over a textured background."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from perception.frames import VideoWriter
from perception.types import Detection


def texture(rng: np.random.Generator, height: int, width: int, blur: float, lo: int, hi: int) -> np.ndarray:
    noise = rng.uniform(0, 255, (height, width)).astype(np.float32)
    noise = cv2.GaussianBlur(noise, (0, 0), blur)
    noise = cv2.normalize(noise, None, lo, hi, cv2.NORM_MINMAX)
    return noise.astype(np.uint8)


@dataclass
class Blob:
    """An animal: a textured ellipse of radii (rx, ry) at (x, y) moving by (vx, vy) per frame."""

    x: float
    y: float
    rx: int
    ry: int
    vx: float
    vy: float
    patch: np.ndarray


class Scene:
    def __init__(
        self, width: int, height: int, blobs: list[tuple[float, float, int, int, float, float]], seed: int = 0
    ):
        rng = np.random.default_rng(seed)
        self.width, self.height = width, height
        self.background = texture(rng, height, width, 3.0, 40, 120)
        self.blobs = [
            Blob(x, y, rx, ry, vx, vy, texture(rng, 2 * ry + 1, 2 * rx + 1, 1.5, 130, 255))
            for x, y, rx, ry, vx, vy in blobs
        ]

    def position(self, blob: Blob, index: int) -> tuple[float, float]:
        return blob.x + blob.vx * (index - 1), blob.y + blob.vy * (index - 1)

    def render(self, index: int) -> tuple[np.ndarray, list[np.ndarray]]:
        """Frame ``index`` (1-based) as BGR, and each blob's full-frame visible mask."""
        image = self.background.copy()
        masks = []
        for blob in self.blobs:
            cx, cy = self.position(blob, index)
            shape = np.zeros((2 * blob.ry + 1, 2 * blob.rx + 1), np.uint8)
            cv2.ellipse(shape, (blob.rx, blob.ry), (blob.rx, blob.ry), 0, 0, 360, 1, -1)
            full = np.zeros((self.height, self.width), bool)
            x0, y0 = int(round(cx)) - blob.rx, int(round(cy)) - blob.ry
            sx0, sy0 = max(0, -x0), max(0, -y0)
            sx1 = min(shape.shape[1], self.width - x0)
            sy1 = min(shape.shape[0], self.height - y0)
            if sx1 > sx0 and sy1 > sy0:
                region = shape[sy0:sy1, sx0:sx1].astype(bool)
                target = image[y0 + sy0 : y0 + sy1, x0 + sx0 : x0 + sx1]
                target[region] = blob.patch[sy0:sy1, sx0:sx1][region]
                full[y0 + sy0 : y0 + sy1, x0 + sx0 : x0 + sx1] = region
            for earlier in masks:
                earlier &= ~full
            masks.append(full)
        return cv2.cvtColor(image, cv2.COLOR_GRAY2BGR), masks

    def detections(self, masks: list[np.ndarray], score: float = 0.9) -> list[Detection]:
        out = []
        for mask in masks:
            if not mask.any():
                continue
            rows, cols = np.nonzero(mask)
            x1, y1, x2, y2 = cols.min(), rows.min(), cols.max() + 1, rows.max() + 1
            out.append(
                Detection(
                    box=(float(x1), float(y1), float(x2), float(y2)),
                    score=score,
                    class_id=22,
                    class_name="zebra",
                    mask=mask[y1:y2, x1:x2].copy(),
                    mask_offset=(int(x1), int(y1)),
                )
            )
        return out


def write_scene(scene: Scene, root, frames: int, video: bool = False) -> None:
    """Write a rendered scene: frames/NNNNNN.png (or video.mp4), masks/NNNNNN.png (uint16 ids), gt/gt.txt."""
    for sub in ("frames", "masks", "gt"):
        (root / sub).mkdir(parents=True, exist_ok=True)
    writer = VideoWriter(root / "video.mp4", 30.0) if video else None
    rows = []
    for index in range(1, frames + 1):
        image, masks = scene.render(index)
        ids = np.zeros(image.shape[:2], np.uint16)
        for animal, mask in enumerate(masks, start=1):
            ids[mask] = animal
            if mask.any():
                r, c = np.nonzero(mask)
                x, y, w, h = c.min(), r.min(), c.max() + 1 - c.min(), r.max() + 1 - r.min()
                rows.append(f"{index},{animal},{x},{y},{w},{h},1,22,1.0")
        if writer is None:
            cv2.imwrite(str(root / "frames" / f"{index:06d}.png"), image)
        else:
            writer.write(image)
        cv2.imwrite(str(root / "masks" / f"{index:06d}.png"), ids)
    if writer is not None:
        writer.close()
    (root / "gt" / "gt.txt").write_text("\n".join(rows) + "\n")
