"""Build the appearance library: real zebras and giraffes cut out of ../shared/data with a segmentation model.

Sources (licences in ``../shared/README.md``):

* ``wildlive-dji0117/frames``: 13 plains zebras walking in 4K DJI frames; every
  other frame of each zebra that stands clear of the others becomes a walk cycle;
* ``kabr/mixed_herd.png``, ``kabr/im_mini-scenes.jpg``, ``kabr/grevys.png``:
  stills, one single-frame cycle per clear animal;
* ``kabr/miniscenes/*.gif``: animal-centred crops of drone video; the centred
  animal over every other frame of the GIF is one walk, trot, run, graze,
  browse or head-up cycle (the occluded and grooming ones are left out).

Zebras are kept by species: the DJI frames, ``im_mini-scenes.jpg`` and the
``ZP`` mini-scenes show plains zebras (the simulation's ``zebra``);
``mixed_herd.png``, ``grevys.png`` and the ``ZG`` mini-scenes show Grevy's
zebras, recorded as ``grevys_zebra``. The two look unlike to a detector: drawn
as the simulation's zebra in ``oblique_herd`` at 4K, yolov8n-seg-320 found 0
of 10 Grevy's cut-outs against 25 of 29 plains-zebra ones.

Each animal is found and segmented by ``yolov8n-seg-320`` through the project's
detector, on a crop around it scaled to the model's 320 px input so the mask
prototypes cover it as finely as they can; the mask, sampled back at the
source resolution, is the cut-out's alpha.

The view of each cut-out:

* heading: from the animal's motion over its cycle, relative to the ground
  (sparse optical flow on the ground around it, which also removes the
  drone's own motion and the GIF crop's following of the animal). An animal
  that barely moves (grazing, a still photograph) gets the principal axis of
  its body (the mask above the legs), which leaves the head end unknown: the
  cycle then records ``head_known: false`` and serves both headings.
* depression: one estimate per source, judged from the imagery (how much of the
  back shows against the legs, the ground's foreshortening): the DJI frames
  about 40 deg, the KABR stills 35-50 deg, the KABR mini-scenes about 40 deg.
  Texture-anisotropy estimates from the ground disagreed with the visible
  horizon of the oblique KABR frames by 20 deg, so they are not used.
* metres per pixel: the mask's horizontal extent against the species' body
  extent at that azimuth (``profile_length_m`` side-on, ``width_m`` head-on).
"""

from __future__ import annotations

import hashlib
import math
import os
import shutil
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

import av
import cv2
import numpy as np

from perception.detector import OnnxDetector, load_detector
from perception.types import Detection, Window
from sim.world.appearance import CUTOUT_SPECIES, FORMAT_VERSION, STILL_GAIT, save_library
from sim.world.species import SPECIES

MODEL = "models/yolov8n-seg-320-fp32.onnx"  # relative to ../shared
DJI_FRAMES = "wildlive-dji0117/frames"
STILLS = {"kabr/mixed_herd.png": 45.0, "kabr/im_mini-scenes.jpg": 50.0, "kabr/grevys.png": 35.0}  # depression, by eye
MINISCENES = "kabr/miniscenes"
_DJI_DEPRESSION_DEG = 40.0
_DJI_FPS = 30.0  # the clip's frame rate (DJI 4K video) ...
_DJI_STEP = 4  # ... of which every fourth frame is kept: 4 per stride of a walk, as the GIFs give
_STILL_UPSCALE = 2.0  # KABR stills show small animals: the model finds them better twice as large
_MINISCENE_STEP = 2  # every other GIF frame: 4 per stride of a walk, and half the model runs
_MINISCENE_DEPRESSION_DEG = 40.0
# Occluded mini-scenes are left out (a bush hides part of the animal), and so is grooming (head turned back).
_GAITS = {"Walk": "walk", "Trot": "trot", "Run": "run", "Graze": "graze", "Browse": "browse", "Head_Up": "stand"}
_CLASSES = tuple(sorted({SPECIES[name].coco_class for name in CUTOUT_SPECIES}))
# Which zebra each source shows (README and stripes: Grevy's are narrow and end in a white belly).
_ZEBRA_OF = {
    DJI_FRAMES: "zebra",
    "kabr/mixed_herd.png": "grevys_zebra",
    "kabr/grevys.png": "grevys_zebra",
    "kabr/im_mini-scenes.jpg": "zebra",
    "ZG": "grevys_zebra",
    "ZP": "zebra",
}
_MODEL_SIDE = 320
_MAX_SIDE_PX = 256  # cut-outs larger than this are stored downscaled: renders seldom need more
_FIND_SCORE = 0.3  # an animal found at this score is looked at closer ...
_CUT_SCORE = 0.5  # ... and cut out where the close look scores this
_MIN_CYCLE_FRAMES = 3
_DRAWN_WHITE = 250  # im_mini-scenes.jpg has its tracks' labels drawn over some animals in pure white
_DRAWN_FRACTION = 0.003
_SHADOW_GREY = 60  # shadows and black stripes are this dark; only a shadow is broad ...
_SHADOW_BREADTH = 0.08  # ... a twelfth of the crop across (a stripe is a twentieth of the body) ...
_SHADOW_SHARE = 0.1  # ... and over this share of the mask
_SAME_ANIMAL_IOS = 0.6
_CROWDED = 0.06  # a cut-out whose box shares this fraction of its area with another animal's is left out
_MOVING_BODY_LENGTHS = 0.25  # total motion below this (in body lengths) leaves the head end unknown
_BUILDER_VERSION = 5  # bump when what the builder makes changes, so caches rebuild


@dataclass
class _Cut:
    """One animal cut out of one image."""

    bgra: np.ndarray
    anchor: tuple[float, float]
    box: np.ndarray  # x1, y1, x2, y2 in the source image
    axis: tuple[float, float]  # principal axis of the body above the legs, image (dx, dy), dx >= 0
    width_px: float  # horizontal extent of the solid mask


@dataclass
class _Track:
    coco_class: int
    cuts: list[_Cut]
    motion: np.ndarray  # summed image motion relative to the ground, source pixels


def missing_sources(data: Path) -> str | None:
    """Why the library cannot be built from ``data`` (``../shared/data``), or None when it can."""
    needed = [data.parent / MODEL, data / DJI_FRAMES, data / MINISCENES, *(data / s for s in STILLS)]
    absent = [str(p) for p in needed if not p.exists()]
    return f"{absent[0]} is absent" if absent else None


def _source_files(data: Path) -> list[Path]:
    return [
        *sorted((data / DJI_FRAMES).glob("*.jpg")),
        *(data / s for s in STILLS),
        *sorted((data / MINISCENES).glob("*.gif")),
    ]


def fingerprint(data: Path) -> str:
    """Changes whenever a source, the model or the builder changes."""
    digest = hashlib.sha256(f"{FORMAT_VERSION}:{_BUILDER_VERSION}".encode())
    for path in [data.parent / MODEL, *_source_files(data)]:
        stat = path.stat()
        digest.update(f"{path.relative_to(data.parent)}:{stat.st_size}:{stat.st_mtime_ns}".encode())
    return digest.hexdigest()[:16]


def build_library(data: Path, out: Path, progress: TextIO | None = None) -> None:
    """Cut every source into cycles and write them to ``out``, replacing what was there at once."""
    started = time.perf_counter()
    detector = load_detector(data.parent / MODEL, class_filter=_CLASSES, score_threshold=0.25)
    # Small animals are searched for in slices of the model's own size, which it does not shrink.
    close = load_detector(
        data.parent / MODEL, class_filter=_CLASSES, score_threshold=0.25, slice_size=_MODEL_SIDE, slice_overlap=0.25
    )
    gifs = [p for p in sorted((data / MINISCENES).glob("*.gif")) if _gait_of(p) is not None]
    jobs = [(DJI_FRAMES, lambda: _dji_tracks(detector, data / DJI_FRAMES))]
    jobs += [(still, lambda s=still: _still_tracks(close, data / s)) for still in STILLS]
    jobs += [(str(g.relative_to(data)), lambda g=g: _miniscene_tracks(close, g)) for g in gifs]
    metas: list[dict] = []
    images: dict[str, np.ndarray] = {}
    # Two sources at a time: the model releases the GIL while it runs, and results keep the sources' order.
    with ThreadPoolExecutor(2, "appearance") as pool:
        results = pool.map(lambda job: job(), [job for _, job in jobs])
        for number, ((source, _), (tracks, depression, gait, fps)) in enumerate(zip(jobs, results), 1):
            for index, track in enumerate(tracks):
                _add_cycle(metas, images, track, source, index, depression, gait, fps)
            if progress is not None:
                print(
                    f"appearance library: {number}/{len(jobs)} {source}: {len(tracks)} animal(s), "
                    f"{len(metas)} cycles so far, {time.perf_counter() - started:.0f} s",
                    file=progress,
                    flush=True,
                )
    staging = out.parent / f".{out.name}.building-{os.getpid()}"
    shutil.rmtree(staging, ignore_errors=True)
    save_library(metas, images, fingerprint(data), staging)
    # Swap the finished folder in whole: a reader never sees half a library.
    retired = out.parent / f".{out.name}.old-{os.getpid()}"
    if out.exists():
        out.rename(retired)
    staging.rename(out)
    shutil.rmtree(retired, ignore_errors=True)
    if progress is not None:
        print(
            f"appearance library: {len(metas)} cycles, {len(images)} cut-outs in {out} "
            f"({time.perf_counter() - started:.0f} s)",
            file=progress,
            flush=True,
        )


def _gait_of(path: Path) -> str | None:
    return _GAITS.get(path.stem.split("-", 1)[1] if "-" in path.stem else "")


def _species_of(track: _Track, source: str) -> str:
    if track.coco_class == SPECIES["giraffe"].coco_class:
        return "giraffe"
    return _ZEBRA_OF.get(source) or _ZEBRA_OF[Path(source).stem.split("0", 1)[0]]


def _add_cycle(
    metas: list[dict],
    images: dict[str, np.ndarray],
    track: _Track,
    source: str,
    index: int,
    depression: float,
    gait: str,
    fps: float,
) -> None:
    species = _species_of(track, source)
    spec = SPECIES[species]
    body_px = np.median([max(c.bgra.shape[:2]) for c in track.cuts])
    moving = np.linalg.norm(track.motion) > _MOVING_BODY_LENGTHS * body_px
    sin_dep = math.sin(math.radians(depression))
    if moving:
        dx, dy = track.motion
    else:
        dx, dy = np.median([c.axis for c in track.cuts], axis=0)
    # An image direction (dx right, dy down) is a ground direction dx to the camera's right and
    # -dy / sin(depression) away from it; the camera's bearing from the animal is behind that.
    relative_heading = math.degrees(math.atan2(dx, -dy / sin_dep))
    azimuth = (180.0 - relative_heading) % 360.0
    side = abs(math.sin(math.radians(relative_heading)))
    extent_m = spec.profile_length_m * side + spec.width_m * math.sqrt(max(0.0, 1.0 - side * side))
    # Large cut-outs are stored smaller, all frames of a cycle alike, so they keep one scale.
    stored = min(1.0, _MAX_SIDE_PX / max(max(c.bgra.shape[:2]) for c in track.cuts))
    m_per_px = float(extent_m / np.median([c.width_px for c in track.cuts]) / stored)
    name = f"{Path(source).stem if Path(source).suffix else Path(source).parts[0]}-{index:02d}"
    speed = {
        "walk": spec.walk_speed_m_s,
        "trot": 0.5 * (spec.walk_speed_m_s + spec.run_speed_m_s),
        "run": spec.run_speed_m_s,
    }.get(gait, spec.graze_speed_m_s)
    frames = []
    for number, cut in enumerate(track.cuts):
        file = f"{name}-{number:02d}.png"
        images[file] = (
            cut.bgra if stored == 1.0 else cv2.resize(cut.bgra, _size(cut.bgra, stored), interpolation=cv2.INTER_AREA)
        )
        # Pixel centres: source (u, v) lands at stored (u + 0.5) * stored - 0.5.
        anchor = [round((c + 0.5) * stored - 0.5, 2) for c in cut.anchor]
        frames.append({"file": file, "anchor": anchor})
    metas.append(
        {
            "name": name,
            "species": species,
            "source": source,
            "gait": gait,
            "azimuth_deg": round(azimuth, 2),
            "depression_deg": depression,
            "head_known": bool(moving),
            "m_per_px": round(m_per_px, 6),
            "metres_per_frame": round(max(speed, 0.05) / fps, 4),
            "frames": frames,
        }
    )


def _detect_whole(detector: OnnxDetector, image: np.ndarray, scale: float = 1.0) -> list[Detection]:
    """Animals found anywhere in ``image`` (in its pixels), searched at ``scale`` by sliced detection."""
    scaled = _resize(image, scale) if scale != 1.0 else image
    return _distinct([_rescaled(d, 1.0 / scale) for d in detector.detect_sliced(scaled) if d.score >= _FIND_SCORE])


def _size(image: np.ndarray, scale: float) -> tuple[int, int]:
    return max(1, round(image.shape[1] * scale)), max(1, round(image.shape[0] * scale))


def _resize(image: np.ndarray, scale: float) -> np.ndarray:
    return cv2.resize(image, _size(image, scale), interpolation=cv2.INTER_CUBIC if scale > 1 else cv2.INTER_AREA)


def _rescaled(d: Detection, scale: float) -> Detection:
    return Detection(tuple(np.asarray(d.box) * scale), d.score, d.class_id, d.class_name)


def _box(d: Detection) -> np.ndarray:
    return np.asarray(d.box, float)


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    ix = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = ix * iy
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return inter / union if union > 0 else 0.0


def _ios(a: np.ndarray, b: np.ndarray) -> float:
    """Intersection over the smaller box."""
    ix = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    smaller = min((a[2] - a[0]) * (a[3] - a[1]), (b[2] - b[0]) * (b[3] - b[1]))
    return ix * iy / smaller if smaller > 0 else 0.0


def _distinct(found: list[Detection]) -> list[Detection]:
    """One detection per animal: a box lying mostly inside a better-scored one is a part or a double of it."""
    kept: list[Detection] = []
    for d in sorted(found, key=lambda d: -d.score):
        if all(_ios(_box(d), _box(k)) < _SAME_ANIMAL_IOS for k in kept):
            kept.append(d)
    return kept


def _crowded(box: np.ndarray, others: list[np.ndarray]) -> bool:
    """Whether another animal's box covers enough of ``box`` to hide or touch part of the animal."""
    area = (box[2] - box[0]) * (box[3] - box[1])
    for other in others:
        ix = max(0.0, min(box[2], other[2]) - max(box[0], other[0]))
        iy = max(0.0, min(box[3], other[3]) - max(box[1], other[1]))
        if ix * iy > _CROWDED * area:
            return True
    return False


def _at_edge(box: np.ndarray, image: np.ndarray, margin: float = 3.0) -> bool:
    height, width = image.shape[:2]
    return bool(box[0] < margin or box[1] < margin or box[2] > width - margin or box[3] > height - margin)


def _cut(
    detector: OnnxDetector, image: np.ndarray, box: np.ndarray, class_id: int
) -> tuple[_Cut | None, list[np.ndarray]]:
    """Segment the animal in ``box`` from a crop around it scaled to the model input.

    Returns the cut-out (None if the model does not find it there) and the
    boxes of the other animals found in the crop, in source pixels.
    """
    height, width = image.shape[:2]
    w, h = box[2] - box[0], box[3] - box[1]
    pad = 0.15 * max(w, h) + 4
    x0, y0 = int(max(0, math.floor(box[0] - pad))), int(max(0, math.floor(box[1] - pad)))
    x1, y1 = int(min(width, math.ceil(box[2] + pad))), int(min(height, math.ceil(box[3] + pad)))
    crop = image[y0:y1, x0:x1]
    scale = _MODEL_SIDE / max(crop.shape[:2])
    scaled = _resize(crop, scale)
    found = [
        d
        for d in detector.detect_windows(scaled, [Window(0, 0, scaled.shape[1], scaled.shape[0])])[0]
        if d.score >= _FIND_SCORE
    ]
    origin = np.array([x0, y0, x0, y0], float)
    target = (box - origin) * scale
    candidates = [d for d in found if d.class_id == class_id and d.mask is not None and d.score >= _CUT_SCORE]
    best = max(candidates, key=lambda d: _iou(_box(d), target), default=None)
    if best is None or _iou(_box(best), target) < 0.5:
        return None, []
    others = [_box(d) / scale + origin for d in _distinct(found) if _ios(_box(d), _box(best)) < _SAME_ANIMAL_IOS]
    mask = np.zeros(scaled.shape[:2], np.float32)
    ox, oy = best.mask_offset
    mask[oy : oy + best.mask.shape[0], ox : ox + best.mask.shape[1]] = best.mask
    alpha = cv2.resize(mask, (crop.shape[1], crop.shape[0]), interpolation=cv2.INTER_AREA)
    solid = alpha >= 0.5
    if np.count_nonzero(solid) < 40 or _annotated(crop, solid) or _with_shadow(crop, solid):
        return None, others
    ys, xs = np.nonzero(alpha >= 0.02)
    cx0, cy0, cx1, cy1 = max(xs.min() - 2, 0), max(ys.min() - 2, 0), xs.max() + 3, ys.max() + 3
    bgra = np.dstack([crop[cy0:cy1, cx0:cx1], np.round(alpha[cy0:cy1, cx0:cx1] * 255).astype(np.uint8)])
    anchor, axis, width_px = _shape_of(bgra[..., 3] >= 128)
    return _Cut(bgra, anchor, _box(best) / scale + origin, axis, width_px), others


def _annotated(crop: np.ndarray, solid: np.ndarray) -> bool:
    """Whether lines or labels drawn over the photograph (pure white, as no lit coat is) cross or cut the animal."""
    near = cv2.dilate(solid.astype(np.uint8), np.ones((7, 7), np.uint8)) > 0
    drawn = np.count_nonzero(crop[near].min(axis=1) >= _DRAWN_WHITE)
    return drawn > _DRAWN_FRACTION * np.count_nonzero(solid)


def _with_shadow(crop: np.ndarray, solid: np.ndarray) -> bool:
    """Whether the mask took in the animal's shadow: a dark region far broader than a stripe."""
    dark = ((cv2.cvtColor(crop, cv2.COLOR_BGR2GRAY) < _SHADOW_GREY) & solid).astype(np.uint8)
    side = max(3, int(max(solid.shape) * _SHADOW_BREADTH))
    broad = cv2.morphologyEx(dark, cv2.MORPH_OPEN, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (side, side)))
    return np.count_nonzero(broad) > _SHADOW_SHARE * np.count_nonzero(solid)


def _shape_of(solid: np.ndarray) -> tuple[tuple[float, float], tuple[float, float], float]:
    """Ground point (under the body, at the lowest hooves), body axis above the legs and horizontal extent of a
    mask.

    The ground point lies under the middle of the body above the legs, not between the hooves: a grazer's
    muzzle and a walker's swinging legs move the lowest pixels, and the animal drawn on them would jump
    along its length when its cycle or its mirror changes (a grazer that turns flips every few seconds).
    """
    ys, xs = np.nonzero(solid)
    top, bottom = ys.min(), ys.max()
    body = ys <= top + 0.65 * (bottom - top + 1)
    anchor = (float(np.median(xs[body])), float(bottom))
    points = np.column_stack([xs[body], ys[body]]).astype(np.float64)
    points -= points.mean(axis=0)
    _, vectors = np.linalg.eigh(points.T @ points)
    dx, dy = vectors[:, -1]
    if dx < 0 or (dx == 0 and dy < 0):
        dx, dy = -dx, -dy
    return anchor, (float(dx), float(dy)), float(xs.max() - xs.min() + 1)


def _ground_motion(previous: np.ndarray, current: np.ndarray, exclude: list[np.ndarray], scale: float) -> np.ndarray:
    """Median image motion of the ground (source pixels) from ``previous`` to ``current``, animals excluded."""
    a = cv2.cvtColor(_resize(previous, scale), cv2.COLOR_BGR2GRAY)
    b = cv2.cvtColor(_resize(current, scale), cv2.COLOR_BGR2GRAY)
    keep = np.full(a.shape, 255, np.uint8)
    for box in exclude:
        x1, y1, x2, y2 = np.round(box * scale).astype(int)
        keep[max(y1 - 4, 0) : y2 + 4, max(x1 - 4, 0) : x2 + 4] = 0
    corners = cv2.goodFeaturesToTrack(a, 300, 0.01, 6, mask=keep)
    if corners is None or len(corners) < 8:
        return np.zeros(2)
    moved, status, _ = cv2.calcOpticalFlowPyrLK(a, b, corners, None, winSize=(21, 21), maxLevel=3)
    good = status.ravel() == 1
    if good.sum() < 8:
        return np.zeros(2)
    return np.median((moved - corners).reshape(-1, 2)[good], axis=0) / scale


def _follow(detector: OnnxDetector, frames: list[np.ndarray], start: Detection, ground: list[np.ndarray]) -> _Track:
    """Cut the animal of ``start`` out of each frame, following it; ``ground[i]`` is the ground's motion into frame i.

    Frames where it stands at the image edge or overlaps another animal are left out.
    """
    box = _box(start)
    cuts, motion = [], np.zeros(2)
    for index, frame in enumerate(frames):
        predicted = box + np.tile(ground[index], 2)
        cut, others = _cut(detector, frame, predicted, start.class_id)
        if cut is None:
            break
        # The animal's own motion: where it is against where the ground alone would have carried it.
        motion += (cut.box[:2] + cut.box[2:]) / 2 - (predicted[:2] + predicted[2:]) / 2
        box = cut.box
        if not _at_edge(box, frame) and not _crowded(box, others):
            cuts.append(cut)
    return _Track(start.class_id, cuts, motion)


def _ground_motions(frames: list[np.ndarray], animals: list[np.ndarray], scale: float) -> list[np.ndarray]:
    """The ground's image motion into each frame from the one before (zero into the first)."""
    return [np.zeros(2)] + [_ground_motion(a, b, animals, scale) for a, b in zip(frames, frames[1:])]


def _dji_tracks(detector: OnnxDetector, folder: Path):
    frames = [cv2.imread(str(p), cv2.IMREAD_COLOR) for p in sorted(folder.glob("*.jpg"))[::_DJI_STEP]]
    first = [d for d in _detect_whole(detector, frames[0]) if d.class_id in _CLASSES]
    # The herd walks slowly: its first-frame boxes, grown, keep the animals out of the ground's motion.
    ground = _ground_motions(frames, [_grown(_box(d), 0.5) for d in first], 0.25)
    tracks = [_follow(detector, frames, subject, ground) for subject in first]
    return [t for t in tracks if len(t.cuts) >= _MIN_CYCLE_FRAMES], _DJI_DEPRESSION_DEG, "walk", _DJI_FPS / _DJI_STEP


def _grown(box: np.ndarray, fraction: float) -> np.ndarray:
    pad = fraction * np.array([-(box[2] - box[0]), -(box[3] - box[1]), box[2] - box[0], box[3] - box[1]])
    return box + pad


def _still_tracks(detector: OnnxDetector, path: Path):
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    detections = [d for d in _detect_whole(detector, image, _STILL_UPSCALE) if d.class_id in _CLASSES]
    found = [_box(d) for d in detections]
    cuts: list[tuple[int, _Cut]] = []
    for box, class_id in zip(found, [d.class_id for d in detections]):
        cut, near = _cut(detector, image, box, class_id)
        if cut is None or _at_edge(cut.box, image) or any(_iou(cut.box, c.box) > 0.5 for _, c in cuts):
            continue
        # A large animal may be found in parts; the parts lie inside its cut-out, other animals do not.
        rivals = [b for b in [*found, *near] if _ios(b, cut.box) < _SAME_ANIMAL_IOS]
        if not _crowded(cut.box, rivals):
            cuts.append((class_id, cut))
    tracks = [_Track(class_id, [cut], np.zeros(2)) for class_id, cut in cuts]
    return tracks, STILLS[str(path.relative_to(path.parents[1]))], STILL_GAIT, 1.0


def _miniscene_tracks(detector: OnnxDetector, path: Path):
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        fps = float(stream.average_rate or 10) / _MINISCENE_STEP
        frames = [f.to_ndarray(format="bgr24") for f in container.decode(stream)][::_MINISCENE_STEP]
    species_class = SPECIES["giraffe" if path.stem.startswith("G") else "zebra"].coco_class
    height, width = frames[0].shape[:2]
    found = [d for d in _detect_whole(detector, frames[0], 2.0) if d.class_id == species_class]
    if not found:
        return [], _MINISCENE_DEPRESSION_DEG, _gait_of(path), fps
    # The mini-scene is cropped around its animal, which therefore stays near the centre.
    centre = np.array([width / 2.0, height / 2.0])
    subject = min(found, key=lambda d: np.linalg.norm((_box(d)[:2] + _box(d)[2:]) / 2 - centre))
    ground = _ground_motions(frames, [_grown(_box(d), 0.3) for d in found], 1.0)
    track = _follow(detector, frames, subject, ground)
    tracks = [track] if len(track.cuts) >= _MIN_CYCLE_FRAMES else []
    return tracks, _MINISCENE_DEPRESSION_DEG, _gait_of(path), fps
