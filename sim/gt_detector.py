"""``sim-gt:SCENE_DIR``: a simulated detector that answers window queries from a scene's truth.

COCO models do not see synthetic sprites, so tracker runs on synthetic scenes
use this instead. Two parts: a truth source (``TruthSource``: the id map of a
frame, uint16, 0 = background, and each animal's class) and the noise model
(``SimGtDetector``, configured by ``SimGtConfig``), which answers
``detect_windows`` / ``detect_sliced`` as a perception.detector.Detector does:
every animal whose visible mask meets a window is reported, clipped to it and
flagged ``at_window_edge`` when clipped. Noise (misses, false positives, box
jitter, scores, mask erosion) is drawn from generators seeded by
(seed, frame, animal) or (seed, frame, window), so answers do not depend on
the order of the queries. It is a test instrument: outputs must say it was used.

``SceneTruth`` reads a rendered scene folder (``masks/NNNNNN.png``,
``gt/gt.txt``); sim.closed_loop.CameraTruth is the live camera of the closed
loop. The frame asked about is the call's FrameContext index (1-based), since
the image alone does not say which frame of the scene it is.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Protocol
from urllib.parse import parse_qsl

import cv2
import numpy as np
from pydantic import Field
from scipy import ndimage

from perception.configuration import ConfigError, StrictModel, validate_mapping
from perception.detection import FrameContext
from perception.motio import MotFormatError, read_mot
from perception.types import Detection, Window

PREFIX = "sim-gt:"
CLASS_NAMES = {20: "elephant", 22: "zebra", 23: "giraffe"}
ZEBRA = 22  # the class of an animal the truth has no row for


class SimGtConfig(StrictModel):
    miss_rate: float = Field(0.1, ge=0.0, le=1.0, description="probability that an animal is missed in a frame")
    false_positive_rate: float = Field(
        0.02,
        ge=0.0,
        le=10.0,
        description="expected false detections per true one in a query (at least one window's worth)",
    )
    box_jitter_px: float = Field(3.0, ge=0.0, le=100.0, description="standard deviation of box corner noise in pixels")
    score_mean: float = Field(0.8, ge=0.0, le=1.0, description="mean score of true detections")
    score_std: float = Field(0.08, ge=0.0, le=1.0, description="standard deviation of true detection scores")
    fp_score_mean: float = Field(0.4, ge=0.0, le=1.0, description="mean score of false detections")
    fp_score_std: float = Field(0.1, ge=0.0, le=1.0, description="standard deviation of false detection scores")
    min_score: float = Field(
        0.25, ge=0.0, le=1.0, description="detections scoring below this are dropped, as by a detector"
    )
    mask_erosion_px: int = Field(0, ge=0, le=50, description="masks are eroded by this many pixels")
    min_visible_px: int = Field(
        20, ge=1, le=100_000, description="smallest visible mask area (px) that can be detected"
    )
    seed: int = Field(0, ge=0, le=2**31 - 1, description="noise seed")


def is_sim_gt(model: str) -> bool:
    return str(model).startswith(PREFIX)


def parse_spec(model: str) -> tuple[Path, SimGtConfig]:
    """``sim-gt:DIR`` or ``sim-gt:DIR?miss_rate=0.1&box_jitter_px=3`` to (scene dir, noise config)."""
    if not is_sim_gt(model):
        raise ValueError(f"not a sim-gt model spec: {model!r}")
    body = model[len(PREFIX) :]
    path, _, query = body.partition("?")
    values = dict(parse_qsl(query, keep_blank_values=True, strict_parsing=False)) if query else {}
    config = validate_mapping(values, SimGtConfig, model)
    return Path(path), config


class TruthSource(Protocol):
    """Where the simulated detector's truth comes from."""

    name: str
    has_masks: bool  # False: the id maps are boxes, and detections carry no mask (as a box-only detector's)

    def id_map(self, index: int, shape: tuple[int, int]) -> np.ndarray:
        """Frame ``index``'s (1-based) uint16 id map of ``shape`` (rows, columns): each pixel the id of the
        animal seen there, 0 for none."""
        ...

    def class_id(self, index: int, animal_id: int) -> int:
        """The COCO class of animal ``animal_id`` on frame ``index``."""
        ...


class SceneTruth:
    """The truth of a scene folder: ``gt/gt.txt``, and ``masks/NNNNNN.png`` where it was rendered.

    Without masks (a human ground truth of real footage has boxes only), each frame's id map is its boxes,
    the larger painted first so that one animal standing in front of another keeps its own box, and the
    detections carry no mask, as a box-only detector's (YOLOX) do.
    """

    def __init__(self, scene_dir: Path | str) -> None:
        self.scene_dir = Path(scene_dir)
        self.name = str(self.scene_dir)
        self.masks_dir = self.scene_dir / "masks"
        gt_path = self.scene_dir / "gt" / "gt.txt"
        if not gt_path.is_file():
            raise ConfigError(f"{self.scene_dir}: no ground truth (gt/gt.txt)")
        self.classes = _read_classes(gt_path)
        self.has_masks = self.masks_dir.is_dir()
        self._boxes = {} if self.has_masks else _read_boxes(gt_path)

    def id_map(self, index: int, shape: tuple[int, int]) -> np.ndarray:
        if not self.has_masks:
            return _painted(self._boxes.get(index, []), shape)
        path = self.masks_dir / f"{index:06d}.png"
        ids = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if ids is None:
            raise ConfigError(f"{path}: missing or unreadable id map")
        if ids.ndim != 2:
            raise ConfigError(f"{path}: expected a single-channel uint16 id map, got shape {ids.shape}")
        return ids

    def class_id(self, index: int, animal_id: int) -> int:
        return self.classes.get((index, animal_id), self.classes.get((0, animal_id), ZEBRA))


class SimGtDetector:
    """Answers detection queries from ``truth``'s id maps, with ``config``'s noise."""

    def __init__(self, truth: TruthSource, config: SimGtConfig | None = None) -> None:
        self.truth = truth
        self.config = config or SimGtConfig()
        self._cached: tuple[int, np.ndarray, list] | None = None

    @property
    def model(self) -> str:
        return f"{PREFIX}{self.truth.name}"

    def detect_sliced(self, frame: np.ndarray, context: FrameContext) -> list[Detection]:
        height, width = frame.shape[:2]
        return self._query(frame, Window(0, 0, width, height), context.index)

    def detect_windows(self, frame: np.ndarray, windows: list[Window], context: FrameContext) -> list[list[Detection]]:
        return [self._query(frame, window, context.index) for window in windows]

    def _frame_truth(self, frame: np.ndarray, index: int) -> tuple[np.ndarray, list]:
        if self._cached is None or self._cached[0] != index:
            ids = self.truth.id_map(index, frame.shape[:2])
            self._cached = (index, ids, ndimage.find_objects(ids.astype(np.int32)))
        _, ids, slices = self._cached
        if ids.shape != frame.shape[:2]:
            raise ConfigError(
                f"{self.truth.name}: id maps are {ids.shape[1]}x{ids.shape[0]} but the frame is "
                f"{frame.shape[1]}x{frame.shape[0]}; render and track at the same resolution"
            )
        return ids, slices

    def _query(self, frame: np.ndarray, window: Window, index: int) -> list[Detection]:
        cfg = self.config
        ids, slices = self._frame_truth(frame, index)
        wx1, wy1 = window.x, window.y
        wx2, wy2 = min(window.x + window.width, ids.shape[1]), min(window.y + window.height, ids.shape[0])
        out: list[Detection] = []
        true_boxes: list[tuple[float, float]] = []
        for label, sl in enumerate(slices, start=1):
            if sl is None:
                continue
            ys, xs = sl
            if xs.stop <= wx1 or xs.start >= wx2 or ys.stop <= wy1 or ys.start >= wy2:
                continue
            rng = np.random.default_rng([cfg.seed, index, label])
            missed = rng.random() < cfg.miss_rate
            jitter = rng.normal(0.0, cfg.box_jitter_px, 4) if cfg.box_jitter_px > 0 else np.zeros(4)
            score = float(np.clip(rng.normal(cfg.score_mean, cfg.score_std), 0.0, 1.0))
            x0, y0 = max(xs.start, wx1), max(ys.start, wy1)
            x1, y1 = min(xs.stop, wx2), min(ys.stop, wy2)
            mask = ids[y0:y1, x0:x1] == label
            if cfg.mask_erosion_px > 0:
                mask = _eroded(ids, label, sl, cfg.mask_erosion_px)[
                    y0 - ys.start : y1 - ys.start, x0 - xs.start : x1 - xs.start
                ]
            if int(mask.sum()) < cfg.min_visible_px:
                continue
            true_boxes.append((xs.stop - xs.start, ys.stop - ys.start))
            if missed or score < cfg.min_score:
                continue
            rows, cols = np.nonzero(mask)
            bx1, by1, bx2, by2 = cols.min() + x0, rows.min() + y0, cols.max() + 1 + x0, rows.max() + 1 + y0
            mask = mask[by1 - y0 : by2 - y0, bx1 - x0 : bx2 - x0]
            box = _jittered((bx1, by1, bx2, by2), jitter, window)
            if box is None:
                continue
            clipped = xs.start < wx1 or ys.start < wy1 or xs.stop > wx2 or ys.stop > wy2
            class_id = self.truth.class_id(index, label)
            out.append(
                Detection(
                    box=box,
                    score=score,
                    class_id=class_id,
                    class_name=CLASS_NAMES.get(class_id, str(class_id)),
                    mask=np.ascontiguousarray(mask) if self.truth.has_masks else None,
                    mask_offset=(int(bx1), int(by1)),
                    at_window_edge=bool(clipped),
                )
            )
        out.extend(self._false_positives(window, wx2, wy2, true_boxes, index))
        return out

    def _false_positives(self, window: Window, wx2: int, wy2: int, true_sizes: list, index: int) -> list[Detection]:
        cfg = self.config
        rng = np.random.default_rng([cfg.seed, index, 1 << 20, window.x, window.y, window.width, window.height])
        count = rng.poisson(cfg.false_positive_rate * max(len(true_sizes), 1))
        out = []
        for _ in range(int(count)):
            if true_sizes:
                bw, bh = true_sizes[int(rng.integers(len(true_sizes)))]
            else:
                bw, bh = float(rng.uniform(30, 120)), float(rng.uniform(30, 120))
            bw, bh = max(4, min(int(bw), wx2 - window.x)), max(4, min(int(bh), wy2 - window.y))
            x = int(rng.integers(window.x, max(window.x + 1, wx2 - bw)))
            y = int(rng.integers(window.y, max(window.y + 1, wy2 - bh)))
            score = float(np.clip(rng.normal(cfg.fp_score_mean, cfg.fp_score_std), 0.0, 1.0))
            if score < cfg.min_score:
                continue
            mask = np.zeros((bh, bw), np.uint8)
            cv2.ellipse(mask, (bw // 2, bh // 2), (max(1, bw // 2), max(1, bh // 2)), 0, 0, 360, 1, -1)
            class_id = int(rng.choice(sorted(CLASS_NAMES)))
            out.append(
                Detection(
                    box=(float(x), float(y), float(x + bw), float(y + bh)),
                    score=score,
                    class_id=class_id,
                    class_name=CLASS_NAMES[class_id],
                    mask=mask.astype(bool),
                    mask_offset=(x, y),
                )
            )
        return out


def _eroded(ids: np.ndarray, label: int, sl: tuple[slice, slice], pixels: int) -> np.ndarray:
    """The animal's whole mask over its bounding slices, eroded as if surrounded by background."""
    ys, xs = sl
    padded = np.pad((ids[ys, xs] == label).astype(np.uint8), pixels)
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * pixels + 1, 2 * pixels + 1))
    return cv2.erode(padded, kernel)[pixels:-pixels, pixels:-pixels].astype(bool)


def _jittered(box, jitter: np.ndarray, window: Window) -> tuple[float, float, float, float] | None:
    x1, y1, x2, y2 = (float(v) for v in box)
    x1, y1, x2, y2 = x1 + jitter[0], y1 + jitter[1], x2 + jitter[2], y2 + jitter[3]
    wx1, wy1, wx2, wy2 = window.box
    x1, x2 = max(x1, wx1), min(x2, wx2)
    y1, y2 = max(y1, wy1), min(y2, wy2)
    if not (math.isfinite(x1) and x2 - x1 >= 1 and y2 - y1 >= 1):
        return None
    return (x1, y1, x2, y2)


def _read_boxes(path: Path) -> dict[int, list[tuple[int, int, int, int, int]]]:
    """frame -> (id, x1, y1, x2, y2) in whole pixels, from MOT rows; rows marked ignore (conf 0) left out."""
    try:
        rows = read_mot(path)
    except MotFormatError as exc:
        raise ConfigError(str(exc)) from None
    boxes: dict[int, list[tuple[int, int, int, int, int]]] = {}
    for frame, track, x, y, w, h, conf in rows[:, :7]:
        if conf != 0.0:
            box = (int(track), math.floor(x), math.floor(y), math.ceil(x + w), math.ceil(y + h))
            boxes.setdefault(int(frame), []).append(box)
    return boxes


def _painted(boxes: list[tuple[int, int, int, int, int]], shape: tuple[int, int]) -> np.ndarray:
    ids = np.zeros(shape, np.uint16)
    for track, x1, y1, x2, y2 in sorted(boxes, key=lambda b: -(b[3] - b[1]) * (b[4] - b[2])):
        if not 0 < track < 65536:
            raise ConfigError(f"ground-truth id {track} does not fit a 16-bit id map (1-65535)")
        ids[max(y1, 0) : max(y2, 0), max(x1, 0) : max(x2, 0)] = track
    return ids


def _read_classes(path: Path) -> dict[tuple[int, int], int]:
    """(frame, id) -> class id from MOT ground truth rows ``frame,id,x,y,w,h,1,class,visibility``."""
    classes: dict[tuple[int, int], int] = {}
    for number, line in enumerate(path.read_text().splitlines(), start=1):
        fields = [f.strip() for f in line.split(",")]
        if len(fields) < 8 or not fields[0]:
            continue
        try:
            frame, track, class_id = int(float(fields[0])), int(float(fields[1])), int(float(fields[7]))
        except ValueError:
            raise ConfigError(f"{path}:{number}: non-numeric ground-truth row {line!r}") from None
        classes[(frame, track)] = class_id
        classes.setdefault((0, track), class_id)
    return classes


def load_sim_gt(model: str) -> SimGtDetector:
    """The detector for a ``sim-gt:SCENE_DIR[?key=value&...]`` model spec."""
    scene_dir, config = parse_spec(model)
    return SimGtDetector(SceneTruth(scene_dir), config)
