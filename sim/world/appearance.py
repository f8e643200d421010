"""Real animal appearance: cut-outs of real drone imagery, each with the view it was seen from.

A :class:`Cycle` is one real animal seen from one view: a run of cut-outs (the
frames of its walk, trot or graze, or a single still) with the azimuth of the
camera relative to the animal's heading (0 = the camera in front of the animal,
90 = on its right, so the head points to the image's right), the depression
of the camera ray below the horizon and the metres per pixel of the cut-outs.
The renderer asks :meth:`AppearanceLibrary.choose` for the cycle whose view is
nearest the ray from its camera to an animal; a horizontal mirror of a cycle
seen at azimuth ``a`` is the view at ``360 - a``.

The library is built from ``../shared/data`` by :mod:`sim.world.cutouts`
(``scripts/build_appearance_library.py``) into a cache outside the repository:
``$WILDLIVE_CACHE/appearance`` or ``~/.cache/wildlive/appearance``. Nothing
derived from ``../shared`` is written into the repository.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import logging
import math
import os
import sys
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import TextIO

import cv2
import numpy as np

from sim.world.sprites import mip_levels

log = logging.getLogger(__name__)

REPO = Path(__file__).resolve().parents[2]
FORMAT_VERSION = 1
CUTOUT_SPECIES = frozenset({"zebra", "grevys_zebra", "giraffe"})  # the species real imagery in ../shared/data shows
MOVING_GAITS = frozenset({"walk", "trot", "run"})
STANDING_GAITS = frozenset({"graze", "browse", "stand", "groom"})
STILL_GAIT = "still"  # a photograph: the gait is unknown, so it serves moving and standing animals alike
VIEW_TOLERANCE_DEG = 20.0  # views this close to the nearest one are alike: individuals pick among them
# An animal keeps the cycle it was drawn with while that cycle's view stays this close to the nearest: each cycle
# is another real individual, and swapping it changes the animal's coat from one frame to the next.
KEEP_TOLERANCE_DEG = 45.0
_MIP_LEVELS = 5


@dataclass(frozen=True)
class CutOut:
    """One frame of a cycle: BGRA mip levels (level k has pixels 2**k larger) and its ground point."""

    levels: tuple[np.ndarray, ...]
    anchor: tuple[float, float]  # level-0 (u, v) of the ground point under the middle of the body, at the hooves

    @property
    def size_px(self) -> tuple[int, int]:
        height, width = self.levels[0].shape[:2]
        return width, height


@dataclass(frozen=True)
class Cycle:
    name: str
    species: str
    source: str  # the file under ../shared/data it was cut from
    gait: str  # walk, trot, run, graze, browse, stand, groom or still
    azimuth_deg: float  # camera bearing from the animal minus the animal's heading, [0, 360)
    depression_deg: float  # camera ray below the horizon
    head_known: bool  # False: the heading is known only up to 180 deg (which end is the head)
    m_per_px: float  # metres per level-0 pixel, from the species' body size
    metres_per_frame: float  # distance the animal walks from one frame of the cycle to the next
    frames: tuple[CutOut, ...]

    def frame_at(self, distance_m: float) -> int:
        """The frame index after walking ``distance_m``: forwards, then backwards (no jump at the end)."""
        count = len(self.frames)
        if count == 1:
            return 0
        step = int(math.floor(max(distance_m, 0.0) / self.metres_per_frame)) % (2 * count - 2)
        return step if step < count else 2 * count - 2 - step


@dataclass(frozen=True)
class ViewChoice:
    cycle: Cycle
    mirrored: bool
    azimuth_deg: float  # the view's azimuth after mirroring (and turning, where the head is unknown)
    distance_deg: float  # angular distance of that view from the requested one


def azimuth_difference(a: float, b: float) -> float:
    """Signed a - b wrapped into [-180, 180)."""
    return (a - b + 180.0) % 360.0 - 180.0


def view_distance(azimuth_a: float, depression_a: float, azimuth_b: float, depression_b: float) -> float:
    return math.hypot(azimuth_difference(azimuth_a, azimuth_b), depression_a - depression_b)


class AppearanceLibrary:
    """Every cycle, by species; chooses the one whose view best matches a camera ray."""

    def __init__(self, cycles: list[Cycle]):
        self.cycles = tuple(cycles)
        self._views: dict[str, list[ViewChoice]] = {}
        for cycle in self.cycles:
            views = self._views.setdefault(cycle.species, [])
            for turn in (0.0,) if cycle.head_known else (0.0, 180.0):
                azimuth = (cycle.azimuth_deg + turn) % 360.0
                views.append(ViewChoice(cycle, False, azimuth, 0.0))
                views.append(ViewChoice(cycle, True, (360.0 - azimuth) % 360.0, 0.0))

    @property
    def species(self) -> frozenset[str]:
        return frozenset(self._views)

    def views(self, species: str) -> list[ViewChoice]:
        """Each cycle of ``species`` as every view it can stand for: as cut, mirrored, and turned where ambiguous."""
        return list(self._views.get(species, []))

    def choose(
        self,
        species: str,
        azimuth_deg: float,
        depression_deg: float,
        moving: bool,
        individual: int,
        keep: str | None = None,
    ) -> ViewChoice | None:
        """The view nearest (azimuth, depression) among cycles of a fitting gait, or None without any.

        Views within :data:`VIEW_TOLERANCE_DEG` of the nearest are alike; each
        ``individual`` keeps its own stable preference among them, so a herd is
        not one animal repeated. ``keep`` names the cycle the animal was drawn
        with last: it stays (as cut, mirrored or turned, whichever view is
        nearest) while within :data:`KEEP_TOLERANCE_DEG` of the nearest view,
        and through a stop (a walking cycle frozen serves a standing animal).
        """
        wanted = MOVING_GAITS if moving else STANDING_GAITS
        views = self.views(species)
        fitting = [v for v in views if v.cycle.gait in wanted or v.cycle.gait == STILL_GAIT] or views
        if not fitting:
            return None
        scored = [self._scored(v, azimuth_deg, depression_deg) for v in fitting]
        nearest = min(v.distance_deg for v in scored)
        keeps_gait = wanted | {STILL_GAIT} | (set() if moving else MOVING_GAITS)
        kept = [
            self._scored(v, azimuth_deg, depression_deg)
            for v in views
            if v.cycle.name == keep and v.cycle.gait in keeps_gait
        ]
        if kept:
            best = min(kept, key=lambda v: v.distance_deg)
            if best.distance_deg <= nearest + KEEP_TOLERANCE_DEG:
                return best
        alike = [v for v in scored if v.distance_deg <= nearest + VIEW_TOLERANCE_DEG]
        return min(alike, key=lambda v: (_preference(individual, v.cycle), v.distance_deg))

    @staticmethod
    def _scored(view: ViewChoice, azimuth_deg: float, depression_deg: float) -> ViewChoice:
        return ViewChoice(
            view.cycle,
            view.mirrored,
            view.azimuth_deg,
            view_distance(view.azimuth_deg, view.cycle.depression_deg, azimuth_deg, depression_deg),
        )


def _preference(individual: int, cycle: Cycle) -> bytes:
    """A stable order of cycles for each individual: the same animal keeps its cycle as it turns."""
    return hashlib.blake2b(f"{individual}:{cycle.name}".encode(), digest_size=8).digest()


def shared_data_dir() -> Path:
    """``../shared/data`` beside the repository (``$WILDLIVE_SHARED`` overrides ``../shared``)."""
    return Path(os.environ.get("WILDLIVE_SHARED", REPO.parent / "shared")) / "data"


def cache_dir() -> Path:
    root = os.environ.get("WILDLIVE_CACHE")
    return (Path(root) if root else Path.home() / ".cache" / "wildlive") / "appearance"


def save_library(cycles_meta: list[dict], images: dict[str, np.ndarray], fingerprint: str, out: Path) -> None:
    """Write a library (``library.json`` and one BGRA PNG per cut-out) into a fresh folder ``out``."""
    (out / "cutouts").mkdir(parents=True)
    for name, bgra in images.items():
        if not cv2.imwrite(str(out / "cutouts" / name), bgra):
            raise OSError(f"{out / 'cutouts' / name}: PNG encoding failed")
    payload = {"version": FORMAT_VERSION, "fingerprint": fingerprint, "cycles": cycles_meta}
    (out / "library.json").write_text(json.dumps(payload, indent=1))


def read_metadata(folder: Path) -> dict | None:
    try:
        payload = json.loads((folder / "library.json").read_text())
    except (OSError, ValueError):
        return None
    return payload if isinstance(payload, dict) and payload.get("version") == FORMAT_VERSION else None


def load_library(folder: Path) -> AppearanceLibrary:
    payload = read_metadata(folder)
    if payload is None:
        raise ValueError(f"{folder}: not an appearance library of format {FORMAT_VERSION}")
    cycles = []
    for meta in payload["cycles"]:
        frames = []
        for frame in meta["frames"]:
            bgra = cv2.imread(str(folder / "cutouts" / frame["file"]), cv2.IMREAD_UNCHANGED)
            if bgra is None or bgra.ndim != 3 or bgra.shape[2] != 4:
                raise ValueError(f"{folder / 'cutouts' / frame['file']}: missing or not a BGRA PNG")
            frames.append(CutOut(mip_levels(bgra, _MIP_LEVELS), tuple(frame["anchor"])))
        cycles.append(
            Cycle(
                meta["name"],
                meta["species"],
                meta["source"],
                meta["gait"],
                meta["azimuth_deg"],
                meta["depression_deg"],
                meta["head_known"],
                meta["m_per_px"],
                meta["metres_per_frame"],
                tuple(frames),
            )
        )
    return AppearanceLibrary(cycles)


@lru_cache(maxsize=1)
def default_library() -> AppearanceLibrary | None:
    """The cached library, built from ``../shared/data`` first if absent or stale; None where it cannot be."""
    return ensure_library(progress=sys.stderr)


def ensure_library(progress: TextIO | None = None, rebuild: bool = False) -> AppearanceLibrary | None:
    from sim.world import cutouts  # the builder needs onnxruntime and the seg model only when it builds

    folder = cache_dir()
    problem = cutouts.missing_sources(shared_data_dir())
    if problem:
        log.warning("appearance: %s; animals are drawn as top-down sprites", problem)
        return None
    fingerprint = cutouts.fingerprint(shared_data_dir())
    folder.parent.mkdir(parents=True, exist_ok=True)
    # One builder at a time (parallel test workers, a demo beside a benchmark); the others wait and load its work.
    with open(folder.parent / f"{folder.name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        meta = read_metadata(folder)
        if rebuild or meta is None or meta.get("fingerprint") != fingerprint:
            cutouts.build_library(shared_data_dir(), folder, progress)
        return load_library(folder)
