"""Top-down textured sprites of zebras, giraffes and elephants.

A sprite is a BGRA image of an animal seen from straight above, head towards
the top of the image, drawn at :data:`SPRITE_M_PER_PX`. The animal's reference
point (its reported position) is the centre of the sprite image, placed where the
centres of the animal's bounding boxes fall at every heading. Mip levels keep the
stripes and patches anti-aliased when the sprite is drawn small.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from scipy.spatial import cKDTree

from sim.world.species import SPECIES

SPRITE_M_PER_PX = 0.01
_MIP_LEVELS = 5


@dataclass(frozen=True)
class Sprite:
    """Mip-mapped BGRA images; level k has pixels 2**k times larger."""

    levels: tuple[np.ndarray, ...]
    m_per_px: float

    @property
    def size_px(self) -> tuple[int, int]:
        height, width = self.levels[0].shape[:2]
        return width, height

    def level_for(self, metres_per_image_px: float) -> int:
        ratio = metres_per_image_px / self.m_per_px
        return int(np.clip(math.floor(math.log2(max(ratio, 1.0))), 0, len(self.levels) - 1))


def make_sprite(species: str, rng: np.random.Generator) -> Sprite:
    """A new individual of ``species`` with its own coat pattern and size."""
    draw = {"zebra": _zebra, "giraffe": _giraffe, "elephant": _elephant}[species]
    scale = rng.uniform(0.92, 1.08)
    length_px = SPECIES[species].length_m * scale / SPRITE_M_PER_PX
    bgra = _centre_on_box_centres(_crop_to_silhouette(draw(rng, length_px)))
    return Sprite(mip_levels(bgra, _MIP_LEVELS), SPRITE_M_PER_PX)


def mip_levels(bgra: np.ndarray, count: int) -> tuple[np.ndarray, ...]:
    """``bgra`` and up to ``count - 1`` halvings of it, stopping before a side drops under 8 pixels."""
    levels = [bgra]
    for _ in range(count - 1):
        h, w = levels[-1].shape[:2]
        if min(h, w) < 8:
            break
        levels.append(_premultiplied_half(levels[-1]))
    return tuple(levels)


def _premultiplied_half(bgra: np.ndarray) -> np.ndarray:
    """Halve an image without dark fringes: average colour weighted by alpha."""
    h, w = bgra.shape[:2]
    h2, w2 = h // 2 * 2, w // 2 * 2
    rgba = bgra[:h2, :w2].astype(np.float32)
    alpha = rgba[..., 3:] / 255.0
    premult = np.concatenate([rgba[..., :3] * alpha, alpha * 255.0], axis=-1)
    small = premult.reshape(h2 // 2, 2, w2 // 2, 2, 4).mean(axis=(1, 3))
    a = small[..., 3:] / 255.0
    colour = np.where(a > 1e-3, small[..., :3] / np.maximum(a, 1e-3), 0.0)
    return np.clip(np.concatenate([colour, small[..., 3:]], axis=-1), 0, 255).astype(np.uint8)


def _crop_to_silhouette(bgra: np.ndarray, pad: int = 6) -> np.ndarray:
    """Crop to the opaque silhouette's bounding box plus a clear border."""
    ys, xs = np.nonzero(bgra[..., 3] >= 128)
    crop = bgra[ys.min() : ys.max() + 1, xs.min() : xs.max() + 1]
    return cv2.copyMakeBorder(crop, pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=(0, 0, 0, 0))


def _centre_on_box_centres(bgra: np.ndarray, angles: int = 24) -> np.ndarray:
    """Pad so the image centre is the point that box centres cluster around over all headings.

    An axis-aligned box around a rotated, front-back asymmetric silhouette is
    not centred on a fixed body point. The least-squares point (the mean of the
    box-centre offsets, each rotated back into the body frame) keeps the
    reported position within a few centimetres of every box centre.
    """
    alpha = bgra[..., 3]
    h, w = alpha.shape
    size = int(math.hypot(h, w)) + 4
    centre = ((w - 1) / 2.0, (h - 1) / 2.0)
    offsets = []
    for k in range(angles):
        matrix = cv2.getRotationMatrix2D(centre, 360.0 * k / angles, 1.0)
        matrix[:, 2] += [(size - 1) / 2.0 - centre[0], (size - 1) / 2.0 - centre[1]]
        ys, xs = np.nonzero(cv2.warpAffine(alpha, matrix, (size, size)) >= 128)
        box_centre = np.array([(xs.min() + xs.max()) / 2.0, (ys.min() + ys.max()) / 2.0]) - (size - 1) / 2.0
        offsets.append(matrix[:, :2].T @ box_centre)
    dx, dy = np.round(np.mean(offsets, axis=0)).astype(int)
    return cv2.copyMakeBorder(
        bgra, max(0, -2 * dy), max(0, 2 * dy), max(0, -2 * dx), max(0, 2 * dx), cv2.BORDER_CONSTANT, value=(0, 0, 0, 0)
    )


class _Canvas:
    """A sprite canvas: x to the animal's right, y towards its tail, in sprite pixels."""

    def __init__(self, width: int, height: int):
        self.alpha = np.zeros((height, width), np.uint8)
        self.colour = np.zeros((height, width, 3), np.float32)
        self.cx = width / 2.0

    def ellipse(
        self,
        centre_y: float,
        half_width: float,
        half_length: float,
        value: float = 255,
        x: float | None = None,
        angle: float = 0.0,
    ) -> np.ndarray:
        layer = np.zeros_like(self.alpha)
        cx = self.cx if x is None else x
        cv2.ellipse(layer, ((cx, centre_y), (2 * half_width, 2 * half_length), angle), int(value), -1, cv2.LINE_AA)
        return layer

    def add(self, layer: np.ndarray, colour: np.ndarray) -> None:
        a = layer.astype(np.float32)[..., None] / 255.0
        self.colour = self.colour * (1 - a) + colour * a
        self.alpha = np.maximum(self.alpha, layer)

    def bgra(self) -> np.ndarray:
        bgr = np.clip(self.colour, 0, 255).astype(np.uint8)
        return np.dstack([bgr, self.alpha])


def _body_shading(shape: tuple[int, int], cx: float, cy: float, half_w: float, half_l: float) -> np.ndarray:
    """Brightness of an ellipsoidal back lit from above-left: a rounded, 3-D look."""
    ys, xs = np.mgrid[0 : shape[0], 0 : shape[1]].astype(np.float32)
    u, v = (xs - cx) / half_w, (ys - cy) / half_l
    nz = np.sqrt(np.clip(1.0 - u * u - v * v, 0.0, 1.0))
    return (0.72 + 0.28 * nz + 0.08 * (-u * 0.7 - v * 0.3))[..., None]


def _zebra(rng: np.random.Generator, length_px: float) -> np.ndarray:
    L = length_px
    w, h = int(L * 0.42), int(L * 1.05)
    canvas = _Canvas(w, h)
    top = (h - L) / 2
    head_y, body_y = top + L * 0.10, top + L * 0.63
    body_hw, body_hl = L * 0.125, L * 0.37
    white = np.array([215, 218, 220], np.float32) * rng.uniform(0.93, 1.02)
    black = np.array([28, 26, 25], np.float32)
    tail = np.zeros_like(canvas.alpha)
    # Tails hang down, so from above only a stub over the rump shows.
    cv2.line(
        tail,
        (int(canvas.cx), int(body_y + body_hl * 0.75)),
        (int(canvas.cx), int(body_y + body_hl * 0.97)),
        255,
        max(2, int(L * 0.02)),
        cv2.LINE_AA,
    )
    neck = np.zeros_like(canvas.alpha)
    pts = np.array(
        [
            [canvas.cx - L * 0.055, head_y + L * 0.05],
            [canvas.cx + L * 0.055, head_y + L * 0.05],
            [canvas.cx + L * 0.09, body_y - body_hl * 0.6],
            [canvas.cx - L * 0.09, body_y - body_hl * 0.6],
        ]
    )
    cv2.fillPoly(neck, [np.round(pts * 16).astype(np.int32)], 255, cv2.LINE_AA, shift=4)
    body = canvas.ellipse(body_y, body_hw, body_hl)
    head = canvas.ellipse(head_y, L * 0.05, L * 0.10)
    ears = np.maximum(
        canvas.ellipse(head_y + L * 0.08, L * 0.018, L * 0.04, x=canvas.cx - L * 0.05, angle=-25),
        canvas.ellipse(head_y + L * 0.08, L * 0.018, L * 0.04, x=canvas.cx + L * 0.05, angle=25),
    )
    silhouette = np.maximum.reduce([neck, body, head, ears])
    canvas.add(silhouette, white)
    canvas.add(tail, black)
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float32)
    # Stripes run across the back and bend into chevrons on the rump.
    along = ys - body_y
    across = np.abs(xs - canvas.cx)
    rump = np.clip((along - body_hl * 0.35) / (body_hl * 0.6), 0.0, 1.0)
    phase = along + across * (0.9 * rump - 0.35 * (1 - rump)) + 3.0 * np.sin(across / (L * 0.03) + rng.uniform(0, 6))
    period = L * rng.uniform(0.045, 0.055)
    stripes = (np.sin(2 * np.pi * phase / period) > -0.1).astype(np.float32)
    dorsal = (across < L * 0.012).astype(np.float32)
    pattern = np.clip(stripes + dorsal, 0, 1)[..., None]
    coat = white * (1 - pattern) + black * pattern
    muzzle = canvas.ellipse(head_y - L * 0.07, L * 0.04, L * 0.04).astype(np.float32)[..., None] / 255.0
    coat = coat * (1 - muzzle) + black * muzzle
    mane = (dorsal[..., None] * (ys < body_y - body_hl * 0.5)[..., None]).astype(np.float32)
    coat = coat * (1 - mane) + black * mane
    coat *= _body_shading((h, w), canvas.cx, body_y, body_hw * 1.2, L * 0.5)
    canvas.add(silhouette, coat)
    return canvas.bgra()


def _giraffe(rng: np.random.Generator, length_px: float) -> np.ndarray:
    L = length_px
    w, h = int(L * 0.36), int(L * 1.05)
    canvas = _Canvas(w, h)
    top = (h - L) / 2
    head_y, body_y = top + L * 0.07, top + L * 0.75
    body_hw, body_hl = L * 0.095, L * 0.25
    neck = np.zeros_like(canvas.alpha)
    pts = np.array(
        [
            [canvas.cx - L * 0.035, head_y + L * 0.06],
            [canvas.cx + L * 0.035, head_y + L * 0.06],
            [canvas.cx + L * 0.085, body_y - body_hl * 0.3],
            [canvas.cx - L * 0.085, body_y - body_hl * 0.3],
        ]
    )
    cv2.fillPoly(neck, [np.round(pts * 16).astype(np.int32)], 255, cv2.LINE_AA, shift=4)
    body = canvas.ellipse(body_y, body_hw, body_hl)
    head = canvas.ellipse(head_y, L * 0.032, L * 0.07)
    horns = np.maximum(
        canvas.ellipse(head_y + L * 0.045, L * 0.01, L * 0.02, x=canvas.cx - L * 0.025),
        canvas.ellipse(head_y + L * 0.045, L * 0.01, L * 0.02, x=canvas.cx + L * 0.025),
    )
    tail = np.zeros_like(canvas.alpha)
    cv2.line(
        tail,
        (int(canvas.cx), int(body_y + body_hl * 0.75)),
        (int(canvas.cx), int(body_y + body_hl * 0.97)),
        255,
        max(2, int(L * 0.015)),
        cv2.LINE_AA,
    )
    silhouette = np.maximum.reduce([neck, body, head, horns, tail])
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float32)
    cell = L * rng.uniform(0.035, 0.045)
    seeds = np.column_stack(
        [rng.uniform(0, w, int(w * h / cell**2 * 1.2)), rng.uniform(0, h, int(w * h / cell**2 * 1.2))]
    )
    distances, _ = cKDTree(seeds).query(np.column_stack([xs.ravel(), ys.ravel()]), k=2)
    edge = (distances[:, 1] - distances[:, 0]).reshape(h, w)
    patch = np.clip((edge - cell * 0.12) / (cell * 0.08), 0, 1)[..., None]
    cream = np.array([150, 200, 225], np.float32)
    brown = np.array([30, 70, 130], np.float32) * rng.uniform(0.85, 1.1)
    coat = cream * (1 - patch) + brown * patch
    coat *= _body_shading((h, w), canvas.cx, body_y, body_hw * 1.3, L * 0.5)
    canvas.add(silhouette, coat)
    return canvas.bgra()


def _elephant(rng: np.random.Generator, length_px: float) -> np.ndarray:
    # From above the trunk hangs down and is foreshortened: the drawn length is head to rump.
    L = length_px * 0.8
    w, h = int(L * 0.5), int(L * 1.05)
    canvas = _Canvas(w, h)
    top = (h - L) / 2
    head_y, body_y = top + L * 0.17, top + L * 0.60
    body_hw, body_hl = L * 0.19, L * 0.40
    trunk = np.zeros_like(canvas.alpha)
    bend = rng.uniform(-0.03, 0.03) * L
    pts = np.array([[canvas.cx, head_y], [canvas.cx + bend * 0.5, top + L * 0.07], [canvas.cx + bend, top + L * 0.02]])
    cv2.polylines(trunk, [np.round(pts * 16).astype(np.int32)], False, 255, max(3, int(L * 0.05)), cv2.LINE_AA, shift=4)
    head = canvas.ellipse(head_y, L * 0.12, L * 0.12)
    # Ears folded back against the shoulders.
    ear_y = head_y + L * 0.11
    ears = np.maximum(
        canvas.ellipse(ear_y, L * 0.06, L * 0.11, x=canvas.cx - L * 0.13, angle=-20),
        canvas.ellipse(ear_y, L * 0.06, L * 0.11, x=canvas.cx + L * 0.13, angle=20),
    )
    body = canvas.ellipse(body_y, body_hw, body_hl)
    tail = np.zeros_like(canvas.alpha)
    cv2.line(
        tail,
        (int(canvas.cx), int(body_y + body_hl * 0.8)),
        (int(canvas.cx), int(body_y + body_hl * 0.97)),
        255,
        max(2, int(L * 0.015)),
        cv2.LINE_AA,
    )
    grey = np.array([105, 110, 115], np.float32) * rng.uniform(0.85, 1.1)
    wrinkles = 0.85 + 0.3 * _coarse_noise(rng, (h, w), max(2, int(L * 0.008)))
    dust = np.array([0.95, 1.0, 1.08], np.float32)  # red dust from wallowing
    skin = grey * dust * wrinkles[..., None]
    canvas.add(body, skin * _body_shading((h, w), canvas.cx, body_y, body_hw * 1.1, body_hl * 1.1))
    canvas.add(tail, skin * 0.6)
    canvas.add(trunk, skin * 0.8)
    canvas.add(head, skin * _body_shading((h, w), canvas.cx, head_y, L * 0.13, L * 0.13))
    canvas.add(ears, skin * 0.85 * _body_shading((h, w), canvas.cx, ear_y, L * 0.25, L * 0.15))
    return canvas.bgra()


def _coarse_noise(rng: np.random.Generator, shape: tuple[int, int], cell: int) -> np.ndarray:
    small = rng.random((shape[0] // cell + 2, shape[1] // cell + 2)).astype(np.float32)
    up = cv2.resize(
        small, ((shape[1] // cell + 2) * cell, (shape[0] // cell + 2) * cell), interpolation=cv2.INTER_CUBIC
    )
    return np.clip(up[: shape[0], : shape[1]], 0, 1)
