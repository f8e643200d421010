"""One adapter per model family: input preparation and raw-output decoding.

An adapter turns a letterboxed BGR image into the tensor its family expects
and turns one image's slice of the outputs into candidate boxes in
model-input pixels. Thresholds, NMS and coordinate mapping are shared and
live in the detector.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from perception.detector.config import ModelFamily
from perception.detector.errors import EXPECTED_LAYOUTS, ModelError
from perception.detector.runtime import ModelInfo

STRIDES = (8, 16, 32)
PROTOTYPES = 32


@dataclass(frozen=True)
class Candidates:
    """Boxes (N, 4) x1,y1,x2,y2 in model-input pixels with scores and classes.

    ``coefficients`` (N, 32) and ``prototypes`` (32, Hm, Wm) are present only
    for segmentation models.
    """

    boxes: np.ndarray
    scores: np.ndarray
    class_ids: np.ndarray
    coefficients: np.ndarray | None = None
    prototypes: np.ndarray | None = None

    def take(self, index: np.ndarray) -> "Candidates":
        return Candidates(
            boxes=self.boxes[index],
            scores=self.scores[index],
            class_ids=self.class_ids[index],
            coefficients=None if self.coefficients is None else self.coefficients[index],
            prototypes=self.prototypes,
        )


def _xywh_to_xyxy(xywh: np.ndarray) -> np.ndarray:
    half = xywh[:, 2:4] / 2
    return np.concatenate([xywh[:, :2] - half, xywh[:, :2] + half], axis=1)


def grid_cells(height: int, width: int) -> int:
    return sum((height // s) * (width // s) for s in STRIDES)


class FamilyAdapter(ABC):
    """What differs between model families; the base of every adapter."""

    family: ModelFamily
    centre_pad: bool
    num_classes: int

    @abstractmethod
    def prepare(self, letterboxed_bgr: np.ndarray) -> np.ndarray:
        """The (3, H, W) float32 input tensor for one letterboxed BGR image."""

    @abstractmethod
    def decode(self, outputs: list[np.ndarray]) -> Candidates:
        """Candidates from one image's outputs (batch axis already removed)."""


class UltralyticsDetect(FamilyAdapter):
    """YOLOv8/YOLO11 detection: output 1x(4+nc)xN of cx,cy,w,h and class scores."""

    family = ModelFamily.ULTRALYTICS_DETECT
    centre_pad = True

    def __init__(self, num_classes: int) -> None:
        self.num_classes = num_classes

    def prepare(self, letterboxed_bgr: np.ndarray) -> np.ndarray:
        rgb = letterboxed_bgr[:, :, ::-1].transpose(2, 0, 1)
        return np.ascontiguousarray(rgb, dtype=np.float32) * np.float32(1 / 255)

    def _split(self, prediction: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        rows = prediction.T
        class_scores = rows[:, 4 : 4 + self.num_classes]
        class_ids = class_scores.argmax(axis=1)
        scores = class_scores[np.arange(len(rows)), class_ids]
        return rows, scores, class_ids

    def decode(self, outputs: list[np.ndarray]) -> Candidates:
        rows, scores, class_ids = self._split(outputs[0])
        return Candidates(_xywh_to_xyxy(rows[:, :4]), scores, class_ids)


class UltralyticsSegment(UltralyticsDetect):
    """YOLOv8/YOLO11 segmentation: 1x(4+nc+32)xN plus prototypes 1x32xHmxWm."""

    family = ModelFamily.ULTRALYTICS_SEGMENT

    def __init__(self, num_classes: int, prototype_output: int) -> None:
        super().__init__(num_classes)
        self.prototype_output = prototype_output

    def decode(self, outputs: list[np.ndarray]) -> Candidates:
        prediction = outputs[1 - self.prototype_output]
        rows, scores, class_ids = self._split(prediction)
        return Candidates(
            boxes=_xywh_to_xyxy(rows[:, :4]),
            scores=scores,
            class_ids=class_ids,
            coefficients=rows[:, 4 + self.num_classes :],
            prototypes=outputs[self.prototype_output],
        )


class YoloX(FamilyAdapter):
    """YOLOX raw grid 1xNx(5+nc): offsets on the stride 8/16/32 grids, objectness, class scores.

    YOLOX takes BGR 0-255 without normalisation and pads at the bottom and
    right only.
    """

    family = ModelFamily.YOLOX
    centre_pad = False

    def __init__(self, num_classes: int, height: int, width: int) -> None:
        self.num_classes = num_classes
        cells, strides = [], []
        for s in STRIDES:
            ys, xs = np.meshgrid(np.arange(height // s), np.arange(width // s), indexing="ij")
            cells.append(np.stack([xs.ravel(), ys.ravel()], axis=1))
            strides.append(np.full(xs.size, s))
        self._cells = np.concatenate(cells).astype(np.float32)
        self._strides = np.concatenate(strides).astype(np.float32)[:, None]

    def prepare(self, letterboxed_bgr: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray(letterboxed_bgr.transpose(2, 0, 1), dtype=np.float32)

    def decode(self, outputs: list[np.ndarray]) -> Candidates:
        rows = outputs[0]
        xy = (rows[:, :2] + self._cells) * self._strides
        wh = np.exp(np.minimum(rows[:, 2:4], 20.0)) * self._strides
        class_scores = rows[:, 5 : 5 + self.num_classes] * rows[:, 4:5]
        class_ids = class_scores.argmax(axis=1)
        scores = class_scores[np.arange(len(rows)), class_ids]
        return Candidates(_xywh_to_xyxy(np.concatenate([xy, wh], axis=1)), scores, class_ids)


def _static(dim: int | str | None) -> int | None:
    return dim if isinstance(dim, int) and dim > 0 else None


def _segment(info: ModelInfo) -> UltralyticsSegment | None:
    shapes = info.output_shapes
    if len(shapes) != 2:
        return None
    ranks = [len(s) for s in shapes]
    if sorted(ranks) != [3, 4]:
        return None
    proto = ranks.index(4)
    if _static(shapes[proto][1]) != PROTOTYPES:
        return None
    channels = _static(shapes[1 - proto][1])
    if channels is None or channels <= 4 + PROTOTYPES:
        return None
    return UltralyticsSegment(channels - 4 - PROTOTYPES, proto)


def _detect(info: ModelInfo, cells: int) -> UltralyticsDetect | None:
    if len(info.output_shapes) != 1 or len(info.output_shapes[0]) != 3:
        return None
    _, channels, anchors = (_static(d) for d in info.output_shapes[0])
    if channels is None or channels <= 4:
        return None
    if anchors == cells or (anchors is None and info.metadata.get("task") == "detect"):
        return UltralyticsDetect(channels - 4)
    return None


def _yolox(info: ModelInfo, cells: int, height: int, width: int) -> YoloX | None:
    if len(info.output_shapes) != 1 or len(info.output_shapes[0]) != 3:
        return None
    _, anchors, channels = (_static(d) for d in info.output_shapes[0])
    if channels is None or channels <= 5 or anchors != cells:
        return None
    return YoloX(channels - 5, height, width)


def recognise_family(
    info: ModelInfo, path: Path, height: int, width: int, override: ModelFamily = ModelFamily.AUTO
) -> FamilyAdapter:
    """The adapter whose output layout ``info`` fits, or ``override``'s where given."""
    cells = grid_cells(height, width)
    by_family = {
        ModelFamily.ULTRALYTICS_SEGMENT: lambda: _segment(info),
        ModelFamily.ULTRALYTICS_DETECT: lambda: _detect(info, cells),
        ModelFamily.YOLOX: lambda: _yolox(info, cells, height, width),
    }
    task = info.metadata.get("task")
    if override is not ModelFamily.AUTO:
        order = [override]
    elif task == "segment":
        order = [ModelFamily.ULTRALYTICS_SEGMENT]
    elif task == "detect":
        order = [ModelFamily.ULTRALYTICS_DETECT]
    else:
        order = list(by_family)
    for family in order:
        adapter = by_family[family]()
        if adapter is not None:
            return adapter
    wanted = f" as {order[0].value}" if len(order) == 1 else ""
    raise ModelError(
        f"{path}: outputs {[list(s) for s in info.output_shapes]} for a {height}x{width} input "
        f"fit no known family{wanted}; {EXPECTED_LAYOUTS}"
    )
