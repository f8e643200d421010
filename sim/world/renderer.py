"""Draws the ground, shadows and animals for one view and derives exact ground truth.

An animal seen obliquely stands up: it is a real cut-out from the appearance
library (:mod:`sim.world.appearance`), the one whose view best matches the
camera's ray to it, drawn as a billboard (:mod:`sim.world.billboards`). Where
the library has no view (elephants, rays steeper than
:data:`MAX_STANDING_DEPRESSION_DEG`, or no library at all) the animal is a flat
top-down sprite lying at its back height, mapped to the image by its own
homography. Either way animals are drawn far to near so nearer ones occlude
farther ones. The instance id map is written with the same geometry, and the
boxes are the tight bounds of each animal's visible pixels in it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Callable

import cv2
import numpy as np

from perception.camera import CameraConfig
from sim.world import billboards
from sim.world.appearance import CUTOUT_SPECIES, AppearanceLibrary, ViewChoice
from sim.world.geometry import PinholeView
from sim.world.ground import GroundTexture
from sim.world.herds import AnimalState
from sim.world.sprites import Sprite

MAX_STANDING_DEPRESSION_DEG = 70.0  # steeper rays see the back more than the side: the library has no such view
_SHADOW_DARKNESS = 0.55
_ALPHA_SOLID = 128  # alpha at or above which a pixel belongs to the animal's mask
_MIN_DEPTH_M = 0.5  # animals (and sprite corners) nearer the camera's plane than this are not drawn
_MOVING_BEHAVIOURS = ("walk", "run")


@dataclass(frozen=True)
class GroundTruthBox:
    """The visible part of one animal in one frame (pixel units, top-left origin)."""

    animal_id: int
    coco_class: int
    x: int
    y: int
    w: int
    h: int
    visibility: float  # visible pixels / pixels of the whole, unoccluded, unclipped animal


@dataclass(frozen=True)
class DrawnAs:
    """How one animal was drawn: a real cut-out (which cycle, frame, mirrored or not) or a top-down sprite."""

    kind: str  # "cutout" or "sprite"
    cycle: str | None = None
    frame: int | None = None
    mirrored: bool = False


SPRITE = DrawnAs("sprite")


@dataclass(frozen=True)
class RenderedFrame:
    image: np.ndarray  # H x W x 3 BGR uint8
    id_map: np.ndarray  # H x W uint16, 0 = ground, else the animal id
    boxes: tuple[GroundTruthBox, ...]
    appearance: dict[int, DrawnAs] = field(default_factory=dict)  # every animal drawn, by id

    @property
    def appearance_counts(self) -> dict[str, int]:
        """How many of the animals in view (those with a box) are real cut-outs and how many sprites."""
        counts = {"cutout": 0, "sprite": 0}
        for box in self.boxes:
            counts[self.appearance.get(box.animal_id, SPRITE).kind] += 1
        return counts


@dataclass(frozen=True)
class _Placed:
    animal: AnimalState
    x0: int
    y0: int
    mask: np.ndarray  # full (unclipped) footprint in the ROI at (x0, y0)
    colour: np.ndarray  # warped BGRA in the same ROI


def body_to_ground(animal: AnimalState, sprite: Sprite) -> np.ndarray:
    """3x3 map from sprite pixels (u, v, 1) to ground (east, north, 1) under the animal."""
    width, height = sprite.size_px
    heading = math.radians(animal.heading_deg)
    forward = np.array([math.sin(heading), math.cos(heading)])
    right = np.array([math.cos(heading), -math.sin(heading)])
    s = sprite.m_per_px
    # u grows to the right of the animal, v towards its tail; the sprite's centre pixel
    # (integer coordinates are pixel centres, as in OpenCV) is the reference point.
    linear = np.column_stack([right * s, -forward * s])
    origin = np.array([animal.east_m, animal.north_m]) - linear @ np.array([(width - 1) / 2.0, (height - 1) / 2.0])
    return np.array([[linear[0, 0], linear[0, 1], origin[0]], [linear[1, 0], linear[1, 1], origin[1]], [0, 0, 1]])


def _level_matrix(level: int) -> np.ndarray:
    """Map mip-level pixel coordinates to level-0 pixel coordinates."""
    f = 2.0**level
    return np.array([[f, 0, 0.5 * (f - 1)], [0, f, 0.5 * (f - 1)], [0, 0, 1]])


def _corners_px(image: np.ndarray) -> np.ndarray:
    height, width = image.shape[:2]
    return np.array([[0, 0], [width, 0], [0, height], [width, height]], float)


def _placed(
    animal: AnimalState, bgra: np.ndarray, matrix: np.ndarray, corners: np.ndarray, affine: bool = False
) -> _Placed | None:
    """``bgra`` warped by ``matrix`` into the image region its ``corners`` span; None where nothing solid lands."""
    roi = _warp_into_roi(bgra, matrix, corners, None, affine=affine)
    if roi is None:
        return None
    x0, y0, colour = roi
    mask = colour[..., 3] >= _ALPHA_SOLID
    if not mask.any():
        return None
    return _Placed(animal, x0, y0, mask, colour)


def _warp_into_roi(
    image: np.ndarray, matrix: np.ndarray, corners_px: np.ndarray, limit: tuple[int, int] | None, affine: bool = False
):
    """Warp ``image`` by ``matrix`` into the pixel box around ``corners_px``.

    Returns (x0, y0, warped) or None when the box is empty. With ``limit``
    (width, height) the box is clipped to the image. ``affine`` says the
    matrix is affine (a cheaper warp).
    """
    x0, y0 = np.floor(corners_px.min(axis=0)).astype(int) - 1
    x1, y1 = np.ceil(corners_px.max(axis=0)).astype(int) + 2
    if limit is not None:
        x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, limit[0]), min(y1, limit[1])
    if x1 <= x0 or y1 <= y0:
        return None
    shift = np.array([[1.0, 0, -x0], [0, 1.0, -y0], [0, 0, 1]])
    size = (int(x1 - x0), int(y1 - y0))
    if affine:
        warped = cv2.warpAffine(
            image, (shift @ matrix)[:2], size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0
        )
    else:
        warped = cv2.warpPerspective(
            image, shift @ matrix, size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0
        )
    return int(x0), int(y0), warped


LibrarySource = Callable[[], AppearanceLibrary | None]


class SceneRenderer:
    """Renders a ground texture, standing cut-outs and sprites; holds no per-frame state.

    ``library`` gives the appearance library, or None to draw every animal as
    a sprite; it is asked for only when an animal could stand (so nadir-only
    users never build it).
    """

    def __init__(self, ground: GroundTexture, shadow_vector_en: np.ndarray, library: LibrarySource | None = None):
        self._ground = ground
        self._shadow = np.asarray(shadow_vector_en, float)
        self._library_source = library

    def render(
        self,
        view: PinholeView,
        animals: list[AnimalState],
        sprites: dict[int, Sprite],
        shadow_heights: dict[int, float],
        cycles: Mapping[int, str] | None = None,
    ) -> RenderedFrame:
        """``cycles``: the cycle each animal was drawn with before, which it keeps while its view allows."""
        camera = view.camera
        if not view.ground_rays_hit():
            raise ValueError("the camera sees the horizon: tilt the gimbal further down")
        image = self._ground.render(view)
        id_map = np.zeros((camera.height, camera.width), np.uint16)
        candidates = [a for a in animals if view.depth([[a.east_m, a.north_m, a.up_m]])[0] > _MIN_DEPTH_M]
        placed = []
        appearance: dict[int, DrawnAs] = {}
        for animal in candidates:
            choice = self._standing_view(view, animal, (cycles or {}).get(animal.animal_id))
            if choice is None:
                self._draw_shadow(image, view, animal, sprites[animal.animal_id], shadow_heights[animal.animal_id])
                item, drawn = self._place(view, animal, sprites[animal.animal_id]), SPRITE
            else:
                frame = choice.cycle.frame_at(animal.distance_m)
                self._draw_standing_shadow(image, view, animal, choice, frame)
                item = self._place_standing(view, animal, choice, frame)
                drawn = DrawnAs("cutout", choice.cycle.name, frame, choice.mirrored)
            if item is not None:
                placed.append(item)
                appearance[animal.animal_id] = drawn
        placed.sort(key=lambda p: -view.depth([[p.animal.east_m, p.animal.north_m, p.animal.up_m]])[0])
        full_area = {}
        for item in placed:
            full_area[item.animal.animal_id] = int(np.count_nonzero(item.mask))
            self._composite(image, id_map, item)
        boxes = _boxes_from_id_map(id_map, placed, full_area)
        if any(camera.distortion):
            image, id_map, boxes = _distort(image, id_map, boxes, camera)
        return RenderedFrame(image, id_map, boxes, appearance)

    def _standing_view(self, view: PinholeView, animal: AnimalState, keep: str | None) -> ViewChoice | None:
        if self._library_source is None or animal.species not in CUTOUT_SPECIES:
            return None
        azimuth, depression = billboards.ground_ray(view, animal)
        if depression > MAX_STANDING_DEPRESSION_DEG:
            return None
        library = self._library_source()
        if library is None:
            return None
        return library.choose(
            animal.species, azimuth, depression, animal.behaviour in _MOVING_BEHAVIOURS, animal.animal_id, keep
        )

    def _place_standing(self, view: PinholeView, animal: AnimalState, choice: ViewChoice, frame: int) -> _Placed | None:
        cutout = choice.cycle.frames[frame]
        if view.depth(np.array([[animal.east_m, animal.north_m, 0.0]]))[0] <= _MIN_DEPTH_M:
            return None
        level = billboards.level_for(choice.cycle, cutout, view, animal)
        matrix = billboards.image_from_cutout(view, animal, choice.cycle, cutout, level, choice.mirrored)
        corners = _project(matrix, _corners_px(cutout.levels[level]))
        if _outside(corners, view.camera):
            return None
        return _placed(animal, cutout.levels[level], matrix, corners, affine=True)

    def _draw_standing_shadow(
        self, image: np.ndarray, view: PinholeView, animal: AnimalState, choice: ViewChoice, frame: int
    ) -> None:
        cutout = choice.cycle.frames[frame]
        # One mip level coarser than drawn gives the shadow a soft penumbra.
        level = min(billboards.level_for(choice.cycle, cutout, view, animal) + 1, len(cutout.levels) - 1)
        alpha = cutout.levels[level][..., 3]
        to_ground = billboards.ground_from_cutout(
            view, animal, choice.cycle, cutout, level, choice.mirrored, self._shadow
        )
        ground = _project(to_ground, _corners_px(alpha))
        if np.any(view.depth(np.column_stack([ground, np.zeros(4)])) <= _MIN_DEPTH_M):
            return
        to_image = view.plane_homography(0.0) @ to_ground
        self._darken(image, alpha, to_image, _project(to_image, _corners_px(alpha)), view)

    def _place(self, view: PinholeView, animal: AnimalState, sprite: Sprite) -> _Placed | None:
        plane = view.plane_homography(animal.up_m)
        to_image = plane @ body_to_ground(animal, sprite)
        width, height = sprite.size_px
        corners_px = np.array([[0, 0], [width, 0], [0, height], [width, height]], float)
        ground = _project(body_to_ground(animal, sprite), corners_px)
        if np.any(view.depth(np.column_stack([ground, np.full(4, animal.up_m)])) <= _MIN_DEPTH_M):
            # Across the camera's plane a sprite projects to unbounded pixels, and no part of it is in view.
            return None
        corners = _project(to_image, corners_px)
        if _outside(corners, view.camera):
            return None
        metres_per_px = _metres_per_pixel(sprite, corners)
        level = sprite.level_for(metres_per_px)
        matrix = to_image @ _level_matrix(level)
        return _placed(animal, sprite.levels[level], matrix, corners)

    def _draw_shadow(
        self, image: np.ndarray, view: PinholeView, animal: AnimalState, sprite: Sprite, height: float
    ) -> None:
        offset = np.array([[1.0, 0, self._shadow[0] * height], [0, 1.0, self._shadow[1] * height], [0, 0, 1]])
        to_image = view.plane_homography(0.0) @ offset @ body_to_ground(animal, sprite)
        width, h = sprite.size_px
        corners = _project(to_image, np.array([[0, 0], [width, 0], [0, h], [width, h]], float))
        # One mip level coarser than needed gives the shadow a soft penumbra.
        level = min(sprite.level_for(_metres_per_pixel(sprite, corners)) + 1, len(sprite.levels) - 1)
        self._darken(image, sprite.levels[level][..., 3], to_image @ _level_matrix(level), corners, view)

    @staticmethod
    def _darken(
        image: np.ndarray, alpha: np.ndarray, to_image: np.ndarray, corners: np.ndarray, view: PinholeView
    ) -> None:
        """Darken the ground under ``alpha`` mapped by ``to_image``: a cast shadow."""
        roi = _warp_into_roi(alpha, to_image, corners, (view.camera.width, view.camera.height))
        if roi is None:
            return
        x0, y0, warped = roi
        region = image[y0 : y0 + warped.shape[0], x0 : x0 + warped.shape[1]]
        keep = 255.0 - _SHADOW_DARKNESS * warped.astype(np.float32)
        region[:] = (region.astype(np.float32) * (keep[..., None] / 255.0)).astype(np.uint8)

    @staticmethod
    def _composite(image: np.ndarray, id_map: np.ndarray, item: _Placed) -> None:
        height, width = id_map.shape
        rh, rw = item.mask.shape
        x0, y0 = max(item.x0, 0), max(item.y0, 0)
        x1, y1 = min(item.x0 + rw, width), min(item.y0 + rh, height)
        if x1 <= x0 or y1 <= y0:
            return
        sub = (slice(y0 - item.y0, y1 - item.y0), slice(x0 - item.x0, x1 - item.x0))
        colour = item.colour[sub]
        alpha = colour[..., 3:].astype(np.float32) / 255.0
        region = image[y0:y1, x0:x1]
        region[:] = (region * (1.0 - alpha) + colour[..., :3] * alpha + 0.5).astype(np.uint8)
        id_region = id_map[y0:y1, x0:x1]
        id_region[item.mask[sub]] = item.animal.animal_id


def _outside(corners: np.ndarray, camera: CameraConfig, margin: float = 4.0) -> bool:
    """Whether the box around image points ``corners`` misses the image."""
    return bool(
        corners[:, 0].max() < -margin
        or corners[:, 1].max() < -margin
        or corners[:, 0].min() > camera.width + margin
        or corners[:, 1].min() > camera.height + margin
    )


def _project(matrix: np.ndarray, points: np.ndarray) -> np.ndarray:
    homogeneous = np.column_stack([points, np.ones(len(points))]) @ matrix.T
    return homogeneous[:, :2] / homogeneous[:, 2:3]


def _metres_per_pixel(sprite: Sprite, corners: np.ndarray) -> float:
    width, height = sprite.size_px
    diagonal_px = max(np.linalg.norm(corners[3] - corners[0]), np.linalg.norm(corners[2] - corners[1]), 1e-6)
    return math.hypot(width, height) * sprite.m_per_px / diagonal_px


def _boxes_from_id_map(
    id_map: np.ndarray, placed: list[_Placed], full_area: dict[int, int]
) -> tuple[GroundTruthBox, ...]:
    height, width = id_map.shape
    boxes = []
    for item in sorted(placed, key=lambda p: p.animal.animal_id):
        rh, rw = item.mask.shape
        x0, y0 = max(item.x0, 0), max(item.y0, 0)
        x1, y1 = min(item.x0 + rw, width), min(item.y0 + rh, height)
        if x1 <= x0 or y1 <= y0:
            continue
        ys, xs = np.nonzero(id_map[y0:y1, x0:x1] == item.animal.animal_id)
        if len(xs) == 0:
            continue
        visibility = len(xs) / full_area[item.animal.animal_id]
        boxes.append(
            GroundTruthBox(
                item.animal.animal_id,
                item.animal.coco_class,
                int(x0 + xs.min()),
                int(y0 + ys.min()),
                int(xs.max() - xs.min() + 1),
                int(ys.max() - ys.min() + 1),
                round(min(visibility, 1.0), 4),
            )
        )
    return tuple(boxes)


_DISTORTION_MAPS: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}


def _distortion_maps(camera: CameraConfig) -> tuple[np.ndarray, np.ndarray]:
    """For every distorted output pixel, where to sample the ideal pinhole render."""
    key = (camera.width, camera.height, camera.hfov_deg, tuple(camera.distortion))
    if key not in _DISTORTION_MAPS:
        k = camera.matrix
        ys, xs = np.mgrid[0 : camera.height, 0 : camera.width].astype(np.float32)
        pixels = np.stack([xs.ravel(), ys.ravel()], axis=-1)[:, None, :]
        ideal = cv2.undistortPoints(pixels, k, np.array(camera.distortion), P=k).reshape(camera.height, camera.width, 2)
        _DISTORTION_MAPS[key] = (ideal[..., 0].copy(), ideal[..., 1].copy())
    return _DISTORTION_MAPS[key]


def _distort(image: np.ndarray, id_map: np.ndarray, boxes, camera: CameraConfig):
    """Apply lens distortion; boxes are re-derived, visibility keeps its ideal-image value."""
    map_x, map_y = _distortion_maps(camera)
    image = cv2.remap(image, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
    id_map = cv2.remap(id_map, map_x, map_y, cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    distorted = []
    for box in boxes:
        ys, xs = np.nonzero(id_map == box.animal_id)
        if len(xs):
            distorted.append(
                GroundTruthBox(
                    box.animal_id,
                    box.coco_class,
                    int(xs.min()),
                    int(ys.min()),
                    int(xs.max() - xs.min() + 1),
                    int(ys.max() - ys.min() + 1),
                    box.visibility,
                )
            )
    return image, id_map, tuple(distorted)
