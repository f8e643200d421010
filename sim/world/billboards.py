"""Standing animals: real cut-outs drawn upright, facing the camera, with their feet on the ground.

A cut-out shows an animal as a camera saw it from some azimuth and
depression. Seen from a similar ray it looks the same, only larger or
smaller: it is drawn as a billboard, scaled by the camera's pixels per metre
at the animal's range, its ground point (between the hooves) on the animal's
ground position and its vertical along the image of the world's vertical.

Its shadow is the cut-out's mask cast on the ground along the sun. Each
column of the cut-out is placed where the body most likely lies along the
camera's view (the body's long axis seen side-on, its width seen head-on)
and each row at its height above the ground, then pushed away from the sun.
"""

from __future__ import annotations

import math

import numpy as np

from sim.world.appearance import Cycle, CutOut
from sim.world.geometry import PinholeView
from sim.world.herds import AnimalState
from sim.world.species import SPECIES


def ground_ray(view: PinholeView, animal: AnimalState) -> tuple[float, float]:
    """(azimuth relative to the animal's heading, depression) of the ray from the animal to the camera, degrees."""
    pose = view.pose
    east, north = pose.east_m - animal.east_m, pose.north_m - animal.north_m
    bearing = math.degrees(math.atan2(east, north))
    depression = math.degrees(math.atan2(pose.up_m, math.hypot(east, north)))
    return (bearing - animal.heading_deg) % 360.0, depression


def level_for(cycle: Cycle, cutout: CutOut, view: PinholeView, animal: AnimalState) -> int:
    """The mip level whose pixels are about one image pixel at the animal's range."""
    image_px_per_cut_px = _px_per_metre(view, animal) * cycle.m_per_px
    level = math.floor(math.log2(max(1.0 / image_px_per_cut_px, 1.0)))
    return int(min(level, len(cutout.levels) - 1))


def image_from_cutout(
    view: PinholeView, animal: AnimalState, cycle: Cycle, cutout: CutOut, level: int, mirrored: bool
) -> np.ndarray:
    """3x3 affine map from level-``level`` cut-out pixels to image pixels."""
    foot = _foot(animal)
    origin = view.project(foot)[0]
    up = view.project(foot + np.array([0.0, 0.0, 1.0]))[0] - origin
    down = -up / max(np.linalg.norm(up), 1e-9)
    right = np.array([down[1], -down[0]])
    scale = _px_per_metre(view, animal) * cycle.m_per_px * 2.0**level
    u0, v0 = _anchor_at(cutout, level)
    across = right * (-scale if mirrored else scale)
    linear = np.column_stack([across, down * scale])
    offset = origin - linear @ np.array([u0, v0])
    return np.array([[*linear[0], offset[0]], [*linear[1], offset[1]], [0.0, 0.0, 1.0]])


def ground_from_cutout(
    view: PinholeView,
    animal: AnimalState,
    cycle: Cycle,
    cutout: CutOut,
    level: int,
    mirrored: bool,
    shadow_en: np.ndarray,
) -> np.ndarray:
    """3x3 affine map from level-``level`` cut-out pixels to the (east, north) of their shadow on the ground."""
    spec = SPECIES[animal.species]
    pose = view.pose
    look = np.array([animal.east_m - pose.east_m, animal.north_m - pose.north_m])
    look /= max(np.linalg.norm(look), 1e-9)
    right = np.array([look[1], -look[0]])
    heading = math.radians(animal.heading_deg)
    along, across = np.array([math.sin(heading), math.cos(heading)]), np.array([math.cos(heading), -math.sin(heading)])
    # Where along the view a column's body lies on average: the body's length and width spread it.
    a, b = along @ right, across @ right
    spread_l, spread_w = (spec.profile_length_m / 4.0) ** 2, (spec.width_m / 4.0) ** 2
    column = (spread_l * a * along + spread_w * b * across) / (spread_l * a * a + spread_w * b * b)
    metres = cycle.m_per_px * 2.0**level
    # A row's height: the cut-out's vertical was foreshortened by the cosine of its camera's depression.
    per_row = metres / math.cos(math.radians(cycle.depression_deg))
    u0, v0 = _anchor_at(cutout, level)
    du = column * (-metres if mirrored else metres)
    dv = -np.asarray(shadow_en, float) * per_row
    base = np.array([animal.east_m, animal.north_m]) - du * u0 - dv * v0
    return np.array([[du[0], dv[0], base[0]], [du[1], dv[1], base[1]], [0.0, 0.0, 1.0]])


def _foot(animal: AnimalState) -> np.ndarray:
    return np.array([animal.east_m, animal.north_m, 0.0])


def _px_per_metre(view: PinholeView, animal: AnimalState) -> float:
    """Image pixels per metre of a surface facing the camera at the animal."""
    return view.camera.fx / float(view.depth(_foot(animal))[0])


def _anchor_at(cutout: CutOut, level: int) -> tuple[float, float]:
    """The anchor in level-``level`` pixel coordinates (pixel centres, as OpenCV's)."""
    f = 2.0**level
    u, v = cutout.anchor
    return (u + 0.5) / f - 0.5, (v + 0.5) / f - 0.5
