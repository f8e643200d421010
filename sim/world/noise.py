"""Seamlessly tiling value noise and wrap-around drawing for texture synthesis."""

from __future__ import annotations

import cv2
import numpy as np


def tiling_noise(rng: np.random.Generator, size: int, cell: int) -> np.ndarray:
    """Smooth noise in [0, 1] of shape (size, size) that repeats with period ``size``.

    A random grid padded by wrap-around and upsampled bicubically is periodic
    as long as ``size`` is a multiple of ``cell``.
    """
    if size % cell:
        raise ValueError(f"texture size {size} is not a multiple of the noise cell {cell}")
    n = size // cell
    grid = rng.random((n, n), dtype=np.float32)
    return upsample_tiling(grid, cell)


def upsample_tiling(image: np.ndarray, factor: int) -> np.ndarray:
    """Bicubic upsampling of a tiling image that keeps it tiling (bicubic may overshoot [0, 1] slightly)."""
    if factor == 1:
        return image
    n = image.shape[0]
    padded = np.pad(image, 2, mode="wrap")
    up = cv2.resize(padded, ((n + 4) * factor, (n + 4) * factor), interpolation=cv2.INTER_CUBIC)
    return up[2 * factor : 2 * factor + n * factor, 2 * factor : 2 * factor + n * factor]


def fractal_noise(rng: np.random.Generator, size: int, cells: list[int], gain: float = 0.55) -> np.ndarray:
    """Sum of octaves of :func:`tiling_noise`, normalised to [0, 1].

    Smooth noise is summed at the coarsest resolution its finest octave allows
    and upsampled once, which is much cheaper than summing at full size.
    """
    work = min(cells)
    while work > 1 and (size % work or any(c % work for c in cells)):
        work -= 1
    work_size = size // work
    total = np.zeros((work_size, work_size), np.float32)
    weight, norm = 1.0, 0.0
    for cell in cells:
        total += weight * tiling_noise(rng, work_size, cell // work)
        norm += weight
        weight *= gain
    total = upsample_tiling(total / norm, work)
    low, high = np.percentile(total[::7, ::7], (0.5, 99.5))
    return np.clip((total - low) / max(high - low, 1e-6), 0.0, 1.0)


def wrap_offsets(size: int) -> list[tuple[int, int]]:
    """Offsets at which to repeat a drawing so shapes crossing an edge wrap around."""
    return [(dx, dy) for dx in (-size, 0, size) for dy in (-size, 0, size)]


def fill_wrapped(canvas: np.ndarray, polygons, color, shift: int = 4, separate: bool = False) -> None:
    """Fill polygons (fixed-point, ``shift`` fractional bits) on a tiling canvas.

    One ``fillPoly`` call fills overlaps by the even-odd rule, so overlapping
    shapes that must read as a union are drawn ``separate``-ly.
    """
    polygons = np.asarray(polygons, np.int32)
    if len(polygons) == 0:
        return
    size = canvas.shape[0]
    low, high = polygons.min(axis=1) >> shift, polygons.max(axis=1) >> shift
    for dx, dy in wrap_offsets(size):
        shift_xy = np.array([dx, dy])
        inside = np.all((high + shift_xy >= 0) & (low + shift_xy < size), axis=1)
        moved = polygons[inside] + (shift_xy << shift).astype(np.int32)
        if separate:
            for polygon in moved:
                cv2.fillPoly(canvas, [polygon], color, lineType=cv2.LINE_AA, shift=shift)
        elif len(moved):
            cv2.fillPoly(canvas, list(moved), color, lineType=cv2.LINE_AA, shift=shift)


def blob_polygons(
    rng: np.random.Generator,
    centres: np.ndarray,
    radii: np.ndarray,
    roughness: float = 0.3,
    points: int = 24,
    shift: int = 4,
) -> np.ndarray:
    """Irregular closed outlines, shape (N, points, 2), in fixed-point pixel units."""
    centres = np.atleast_2d(np.asarray(centres, float))
    radii = np.atleast_1d(np.asarray(radii, float))
    angles = np.linspace(0.0, 2.0 * np.pi, points, endpoint=False)
    count = len(radii)
    harmonics = np.zeros((count, points))
    for k in range(2, 6):
        amplitude = rng.normal(0.0, roughness / k, size=(count, 1))
        phase = rng.uniform(0.0, 2.0 * np.pi, size=(count, 1))
        harmonics += amplitude * np.cos(k * angles + phase)
    r = radii[:, None] * np.clip(1.0 + harmonics, 0.4, 1.8)
    xy = np.stack([centres[:, :1] + r * np.cos(angles), centres[:, 1:] + r * np.sin(angles)], axis=-1)
    return np.round(xy * (1 << shift)).astype(np.int32)
