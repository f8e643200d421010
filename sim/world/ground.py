"""Procedural savanna ground rendered by warping tiling texture layers.

The ground is flat, so each texture layer maps to the image through one
homography. Three layers with non-commensurate periods and rotations are
multiplied together, so no repeat is visible within a frame:

* macro (1 m texels, ~1 km period): broad tint of green and dry grass and soil;
* meso (5 cm texels, ~154 m period): grass colour, bare soil, pebbles, tufts and
  bushes with shadows cast away from the sun: the corners optical flow tracks;
* micro (1.2 cm texels, ~14 m period): grass blades, mip-mapped so the detail
  stays anti-aliased at any altitude.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from sim.scenario import GroundConfig
from sim.world.geometry import PinholeView
from sim.world.noise import blob_polygons, fill_wrapped, fractal_noise, tiling_noise, wrap_offsets

_MACRO = (1024, 1.0, 0.31)  # size px, metres per texel, rotation rad
_MESO = (3072, 0.05, 0.19)
_MICRO = (1152, 0.012, 0.83)
_MACRO_SUBSAMPLE = 8  # the macro tint is smooth, so it is warped at 1/8 resolution

# BGR colours of the Laikipia plateau in the dry season.
_DRY_GRASS = np.array([92, 152, 172], np.float32)
_GREEN_GRASS = np.array([70, 128, 118], np.float32)
_SOIL = np.array([78, 112, 146], np.float32)
_BUSH = np.array([42, 78, 58], np.float32)


def sun_shadow_vector(config: GroundConfig) -> np.ndarray:
    """Horizontal (east, north) shadow offset per metre of height above the ground."""
    azimuth = math.radians(config.sun_azimuth_deg)
    length = 1.0 / math.tan(math.radians(config.sun_elevation_deg))
    return -length * np.array([math.sin(azimuth), math.cos(azimuth)])


@dataclass(frozen=True)
class _Layer:
    texture: tuple[np.ndarray, ...]  # mip levels; level k has texels 2**k times larger
    ground_from_texel: np.ndarray  # 3x3, level 0 texel (u, v, 1) -> (east, north, 1)
    texel_m: float

    @classmethod
    def build(cls, texture: np.ndarray, texel_m: float, rotation: float, offset, levels: int = 1) -> "_Layer":
        c, s = math.cos(rotation), math.sin(rotation)
        # v grows southwards in the texture, as rows do in an image.
        g = np.array([[c * texel_m, s * texel_m, offset[0]], [s * texel_m, -c * texel_m, offset[1]], [0, 0, 1]])
        mips = [texture]
        for _ in range(levels - 1):
            h, w = mips[-1].shape[:2]
            mips.append(cv2.resize(mips[-1], (w // 2, h // 2), interpolation=cv2.INTER_AREA))
        return cls(tuple(mips), g, texel_m)

    def warp(self, image_from_ground: np.ndarray, size: tuple[int, int], gsd_m: float) -> np.ndarray:
        level = int(np.clip(math.floor(math.log2(max(gsd_m / self.texel_m, 1.0))), 0, len(self.texture) - 1))
        scale = np.diag([2.0**level, 2.0**level, 1.0])
        half_texel = np.array([[1, 0, 0.5 * (2.0**level - 1)], [0, 1, 0.5 * (2.0**level - 1)], [0, 0, 1]])
        matrix = image_from_ground @ self.ground_from_texel @ half_texel @ scale
        return cv2.warpPerspective(
            self.texture[level], matrix, size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_WRAP
        )


class GroundTexture:
    """The savanna ground of one world seed; :meth:`render` draws it for a view."""

    def __init__(self, config: GroundConfig, seed: int):
        rng = np.random.default_rng([seed, 0x6A0])
        offsets = rng.uniform(-500.0, 500.0, size=(3, 2))
        self._macro = _Layer.build(_macro_texture(rng, config), _MACRO[1], _MACRO[2], offsets[0])
        self._meso = _Layer.build(_meso_texture(rng, config, _MESO[2]), _MESO[1], _MESO[2], offsets[1], levels=4)
        self._micro = _Layer.build(_micro_texture(rng), _MICRO[1], _MICRO[2], offsets[2], levels=5)

    def render(self, view: PinholeView) -> np.ndarray:
        """BGR uint8 image of the ground seen from ``view`` (ideal pinhole)."""
        size = (view.camera.width, view.camera.height)
        homography = view.plane_homography(0.0)
        gsd = _centre_gsd(view)
        # A layer magnified by 2x or more loses nothing when warped at a lower resolution and upsampled.
        meso_subsample = int(2 ** np.clip(math.floor(math.log2(max(_MESO[1] / gsd, 1.0))), 0, 2))
        meso = _warp_subsampled(self._meso, homography, size, gsd, meso_subsample)
        micro = self._micro.warp(homography, size, gsd)
        tint = _warp_subsampled(self._macro, homography, size, gsd, _MACRO_SUBSAMPLE)
        image = cv2.multiply(meso, tint, scale=1.0 / 128.0)
        return cv2.multiply(image, cv2.cvtColor(micro, cv2.COLOR_GRAY2BGR), scale=1.0 / 128.0)


def _warp_subsampled(layer: _Layer, homography: np.ndarray, size: tuple[int, int], gsd: float, k: int) -> np.ndarray:
    """Warp ``layer`` at 1/k resolution, then upsample bilinearly to ``size``."""
    if k == 1:
        return layer.warp(homography, size, gsd)
    low_size = (max(1, -(-size[0] // k)), max(1, -(-size[1] // k)))
    # Low-resolution pixel i is centred on full-resolution pixel k*i + (k-1)/2, as cv2.resize assumes.
    to_low = np.array([[1.0 / k, 0, -(k - 1) / (2 * k)], [0, 1.0 / k, -(k - 1) / (2 * k)], [0, 0, 1]])
    low = layer.warp(to_low @ homography, low_size, gsd * k)
    return cv2.resize(low, size, interpolation=cv2.INTER_LINEAR)


def _centre_gsd(view: PinholeView) -> float:
    """Ground metres per pixel at the image centre, along the coarser direction."""
    cx, cy = view.camera.width / 2.0, view.camera.height / 2.0
    inverse = np.linalg.inv(view.plane_homography(0.0))
    pts = np.array([[cx, cy, 1.0], [cx + 1.0, cy, 1.0], [cx, cy + 1.0, 1.0]]) @ inverse.T
    pts = pts[:, :2] / pts[:, 2:3]
    return float(max(np.linalg.norm(pts[1] - pts[0]), np.linalg.norm(pts[2] - pts[0])))


def _macro_texture(rng: np.random.Generator, config: GroundConfig) -> np.ndarray:
    size = _MACRO[0]
    greenness = fractal_noise(rng, size, [256, 128, 64, 32])
    brightness = fractal_noise(rng, size, [128, 64, 32, 16, 8])
    soil = fractal_noise(rng, size, [256, 128, 64, 32, 16])
    bare = np.clip((soil - (1.0 - 0.6 * config.soil_fraction)) * 6.0, 0.0, 1.0)[..., None]
    grass = _GREEN_GRASS * greenness[..., None] + _DRY_GRASS * (1.0 - greenness[..., None])
    colour = (grass * (1.0 - bare) + _SOIL * bare) * (0.85 + 0.3 * brightness[..., None])
    # A tint around 128 per channel that the meso layer is multiplied by.
    tint = 128.0 * colour / colour.mean(axis=(0, 1))
    return np.clip(tint, 0, 255).astype(np.uint8)


def _meso_texture(rng: np.random.Generator, config: GroundConfig, rotation: float) -> np.ndarray:
    size, texel = _MESO[0], _MESO[1]
    px_per_m = 1.0 / texel
    greenness = fractal_noise(rng, size, [768, 384, 192, 96, 48, 24])
    grain = fractal_noise(rng, size, [24, 12, 6, 3], gain=0.7)
    grain *= 0.5
    grain += 0.75
    soil_noise = fractal_noise(rng, size, [384, 192, 96, 48, 24, 12, 6], gain=0.6)
    threshold = float(np.quantile(soil_noise[::5, ::5], 1.0 - config.soil_fraction))
    bare = np.clip((soil_noise - threshold) * 12.0, 0.0, 1.0)
    del soil_noise
    soil_shade = np.clip(tiling_noise(rng, size, 3), 0.0, 1.0)
    soil_shade *= 0.4
    soil_shade += 0.8
    image = np.empty((size, size, 3), np.uint8)
    # Channel by channel, in place: the full-size float arrays are large.
    for c in range(3):
        channel = _DRY_GRASS[c] + (_GREEN_GRASS[c] - _DRY_GRASS[c]) * greenness
        channel *= grain
        channel += (_SOIL[c] * soil_shade - channel) * bare
        image[..., c] = np.clip(channel, 0, 255)
    del greenness, grain, bare, soil_shade

    # The shadow direction in texel units: ground (east, north) -> texel (u, v).
    c, s = math.cos(rotation), math.sin(rotation)
    shadow_en = sun_shadow_vector(config)
    shadow_uv = np.array([c * shadow_en[0] + s * shadow_en[1], s * shadow_en[0] - c * shadow_en[1]]) * px_per_m

    _draw_spots(
        rng,
        image,
        count=int(size * size * texel**2 * 1.5),
        radius_px=(1.0, 3.5),
        colours=[(40, 60, 75), (60, 95, 105), (45, 80, 90), (140, 170, 185)],
    )
    area_ha = (size * texel) ** 2 / 1e4
    _draw_bushes(rng, image, int(config.bush_density_per_ha * area_ha), px_per_m, shadow_uv)
    return image


def _draw_spots(rng, image, count: int, radius_px: tuple[float, float], colours) -> None:
    """Tufts and pebbles: small dark and bright blobs that give the flow corners."""
    size = image.shape[0]
    centres = rng.uniform(0, size, size=(count, 2))
    radii = rng.uniform(*radius_px, size=count)
    picks = rng.integers(0, len(colours), size=count)
    for index, colour in enumerate(colours):
        chosen = picks == index
        fill_wrapped(image, blob_polygons(rng, centres[chosen], radii[chosen], roughness=0.35, points=8), colour)


def _draw_bushes(rng, image, count: int, px_per_m: float, shadow_uv: np.ndarray) -> None:
    size = image.shape[0]
    centres = rng.uniform(0, size, size=(count, 2))
    radii_m = rng.gamma(3.0, 0.45, size=count) + 0.4
    heights_m = np.clip(radii_m * rng.uniform(0.8, 1.6, size=count), 0.5, 5.0)
    outlines = blob_polygons(rng, centres, radii_m * px_per_m, roughness=0.35, points=32)
    shadow = np.zeros(image.shape[:2], np.uint8)
    offsets = np.round(shadow_uv[None, :] * heights_m[:, None] * 0.6 * 16).astype(np.int32)
    fill_wrapped(shadow, outlines + offsets[:, None, :], 255, separate=True)
    shadow = cv2.GaussianBlur(shadow, (0, 0), 1.5)
    darken = 1.0 - 0.55 * shadow.astype(np.float32)[..., None] / 255.0
    image[:] = np.clip(image * darken, 0, 255).astype(np.uint8)
    for outline, radius in zip(outlines, radii_m):
        shade = _BUSH * rng.uniform(0.75, 1.2)
        fill_wrapped(image, [outline], tuple(float(v) for v in shade))
        # Sunlit leaf clumps on the side away from the shadow.
        centre = outline.mean(axis=0) / 16.0
        clumps = int(4 + radius * 6)
        sunward = -shadow_uv / max(np.linalg.norm(shadow_uv), 1e-6)
        spots = (
            centre
            + sunward * radius * px_per_m * rng.uniform(0.0, 0.5, size=(clumps, 1))
            + rng.normal(0.0, radius * px_per_m * 0.35, size=(clumps, 2))
        )
        light = np.clip(shade * rng.uniform(1.1, 1.35), 0, 255)
        sizes = radius * px_per_m * rng.uniform(0.12, 0.3, size=clumps)
        fill_wrapped(
            image,
            blob_polygons(rng, spots, sizes, roughness=0.3, points=10),
            tuple(float(v) for v in light),
            separate=True,
        )


def _micro_texture(rng: np.random.Generator) -> np.ndarray:
    size = _MICRO[0]
    base = 128.0 + 22.0 * (fractal_noise(rng, size, [32, 16, 8, 4], gain=0.8) - 0.5)
    image = np.clip(base, 0, 255).astype(np.uint8)
    count = size * size // 40
    starts = rng.uniform(0, size, size=(count, 2))
    angles = rng.normal(0.0, 1.0, size=count) + rng.uniform(0, np.pi)
    lengths = rng.uniform(4.0, 14.0, size=count)
    ends = starts + lengths[:, None] * np.column_stack([np.cos(angles), np.sin(angles)])
    lines = np.round(np.stack([starts, ends], axis=1) * 16).astype(np.int32)
    shades = rng.choice([92, 108, 150, 170], size=count)
    for shade in np.unique(shades):
        chosen = lines[shades == shade]
        for dx, dy in wrap_offsets(size):
            moved = chosen + np.array([dx * 16, dy * 16], np.int32)
            cv2.polylines(image, list(moved), False, int(shade), 1, cv2.LINE_AA, shift=4)
    return image
