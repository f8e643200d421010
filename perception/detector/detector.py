"""The detector: windows in, frame-coordinate detections out."""

from __future__ import annotations

import logging
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import onnxruntime as ort

from perception.detector.coco import COCO_NAMES
from perception.detector.config import DetectorConfig
from perception.detector.errors import EXPECTED_LAYOUTS, DetectorError, ModelError
from perception.detector.families import Candidates, FamilyAdapter, UltralyticsSegment, recognise_family
from perception.detector.images import check_frame
from perception.detector.letterbox import Letterbox, letterbox
from perception.detector.masks import box_mask, mask_logits
from perception.detector.nms import nms
from perception.detection import FrameContext
from perception.detector.runtime import ModelInfo, model_info, open_session
from perception.detector.refine import refine_detections, refinement_windows
from perception.detector.slicing import merge_detections, sliced_windows
from perception.types import Detection, Window, WindowKind

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class _Region:
    """A window clipped to the frame: pixel bounds [x0, x1) x [y0, y1)."""

    x0: int
    y0: int
    x1: int
    y1: int
    frame_width: int
    frame_height: int

    @classmethod
    def of(cls, window: Window, frame_width: int, frame_height: int) -> "_Region":
        x1 = min(window.x + window.width, frame_width)
        y1 = min(window.y + window.height, frame_height)
        if window.x >= frame_width or window.y >= frame_height:
            raise DetectorError(f"{window} lies outside the {frame_width}x{frame_height} frame")
        return cls(window.x, window.y, x1, y1, frame_width, frame_height)

    def touches_inner_side(self, box: np.ndarray, margin: float) -> bool:
        """Whether ``box`` reaches a side of the window that is not also the frame's edge."""
        x1, y1, x2, y2 = box
        return bool(
            (self.x0 > 0 and x1 <= self.x0 + margin)
            or (self.y0 > 0 and y1 <= self.y0 + margin)
            or (self.x1 < self.frame_width and x2 >= self.x1 - margin)
            or (self.y1 < self.frame_height and y2 >= self.y1 - margin)
        )


class OnnxDetector:
    """A YOLO-family ONNX model run over frame windows.

    Build one with :func:`load_detector`. Frames are BGR uint8 arrays as
    OpenCV decodes them.
    """

    def __init__(
        self,
        session: ort.InferenceSession,
        info: ModelInfo,
        adapter: FamilyAdapter,
        config: DetectorConfig,
        provider: str,
        input_height: int,
        input_width: int,
        class_names: tuple[str, ...],
    ) -> None:
        self._session = session
        self._info = info
        self._adapter = adapter
        self.config = config
        self.provider = provider
        self._input_height = input_height
        self._input_width = input_width
        self.class_names = class_names
        self._kept_classes = np.asarray(config.class_filter, dtype=np.int64)

    @property
    def input_size(self) -> tuple[int, int]:
        """The model input as (width, height) in pixels."""
        return (self._input_width, self._input_height)

    @property
    def family(self) -> str:
        return self._adapter.family.value

    @property
    def dynamic_batch(self) -> bool:
        return self._info.dynamic_batch

    @property
    def path(self) -> Path:
        return Path(self.config.model)

    def detect_windows(
        self, frame: np.ndarray, windows: list[Window], context: FrameContext | None = None
    ) -> list[list[Detection]]:
        """Detections for each window, in frame pixels, one list per window in order.

        ``context`` is not needed: the pixels say everything a model sees.

        Windows reaching past the frame are clipped to it. A window larger or
        smaller than the model input is letterboxed into it (shrunk, never
        enlarged, so animals keep the scale the slices give them).
        """
        frame = check_frame(frame)
        height, width = frame.shape[:2]
        regions = [_Region.of(w, width, height) for w in windows]
        placements: list[Letterbox] = []
        tensors = []
        for region in regions:
            crop = frame[region.y0 : region.y1, region.x0 : region.x1]
            image, placement = letterbox(crop, self._input_width, self._input_height, self._adapter.centre_pad)
            placements.append(placement)
            tensors.append(self._adapter.prepare(image))
        outputs = self._infer(tensors)
        return [
            self._detections(out, placement, region) for out, placement, region in zip(outputs, placements, regions)
        ]

    def detect_sliced(self, frame: np.ndarray, context: FrameContext | None = None) -> list[Detection]:
        """Sliced full-frame detection, one detection per animal across the overlapping slices."""
        frame = check_frame(frame)
        height, width = frame.shape[:2]
        windows = sliced_windows(width, height, self.config.slice_size, self.config.slice_overlap)
        if self.config.full_frame_pass:
            windows.append(Window(0, 0, width, height, WindowKind.FULL))
        per_window = self.detect_windows(frame, windows)
        merged = merge_detections(list(zip(windows, per_window)), self.config.nms_iou, self.config.merge_ios)
        if not self.config.refine_native or self.config.slice_size <= max(self.input_size):
            return merged
        return self.refine(frame, merged)

    def refine(self, frame: np.ndarray, detections: list[Detection]) -> list[Detection]:
        """``detections`` with each box a native-scale view tightens replaced (see perception.detector.refine)."""
        height, width = frame.shape[:2]
        windows = refinement_windows(detections, self.input_size, (width, height))
        run = [w for w in windows if w is not None]
        found = iter(self.detect_windows(frame, run) if run else [])
        views = [next(found) if w is not None else None for w in windows]
        return refine_detections(detections, views, self.config.refine_min_iou, self.config.nms_iou)

    def _infer(self, tensors: list[np.ndarray]) -> list[list[np.ndarray]]:
        """Per-window outputs (batch axis removed), batching where the model allows."""
        chunk = self.config.max_batch if self.dynamic_batch else 1
        batches = [np.stack(tensors[start : start + chunk]) for start in range(0, len(tensors), chunk)]
        if self.config.concurrent_runs > 1 and len(batches) > 1:
            # onnxruntime sessions may be run from several threads at once, and release the GIL while they run.
            with ThreadPoolExecutor(min(self.config.concurrent_runs, len(batches)), "detect") as pool:
                outputs = list(pool.map(self._run, batches))
        else:
            outputs = [self._run(batch) for batch in batches]
        return [
            [out[i] for out in batch_outputs]
            for batch_outputs, batch in zip(outputs, batches)
            for i in range(len(batch))
        ]

    def _run(self, batch: np.ndarray) -> list[np.ndarray]:
        return self._session.run(None, {self._info.input_name: batch})

    def _detections(self, outputs: list[np.ndarray], placement: Letterbox, region: _Region) -> list[Detection]:
        candidates = self._adapter.decode(outputs)
        keep = candidates.scores >= self.config.score_threshold
        if self._kept_classes.size:
            keep &= np.isin(candidates.class_ids, self._kept_classes)
        candidates = candidates.take(np.flatnonzero(keep))
        if not len(candidates.scores):
            return []
        candidates = candidates.take(
            nms(candidates.boxes, candidates.scores, candidates.class_ids, self.config.nms_iou)
        )
        boxes = placement.to_crop(candidates.boxes)
        boxes[:, [0, 2]] = np.clip(boxes[:, [0, 2]] + region.x0, region.x0, region.x1)
        boxes[:, [1, 3]] = np.clip(boxes[:, [1, 3]] + region.y0, region.y0, region.y1)
        # Boxes wholly in the letterbox padding collapse to zero size when clipped.
        solid = np.flatnonzero((boxes[:, 2] > boxes[:, 0]) & (boxes[:, 3] > boxes[:, 1]))
        candidates, boxes = candidates.take(solid), boxes[solid]
        masks = self._masks(candidates, boxes, placement, region)
        # The model places a box side to within a pixel or two of its input, so a window it shrinks cuts boxes
        # that many input pixels, not frame pixels, from its side.
        edge_margin = self.config.edge_margin / placement.scale
        return [
            Detection(
                box=tuple(boxes[i]),
                score=float(min(1.0, max(0.0, candidates.scores[i]))),
                class_id=int(candidates.class_ids[i]),
                class_name=self._name(int(candidates.class_ids[i])),
                mask=masks[i][0] if masks else None,
                mask_offset=masks[i][1] if masks else (0, 0),
                at_window_edge=region.touches_inner_side(boxes[i], edge_margin),
            )
            for i in range(len(boxes))
        ]

    def _masks(
        self, candidates: Candidates, boxes: np.ndarray, placement: Letterbox, region: _Region
    ) -> list[tuple[np.ndarray, tuple[int, int]]]:
        if not isinstance(self._adapter, UltralyticsSegment):
            return []
        logits = mask_logits(candidates.coefficients, candidates.prototypes)
        input_per_prototype = self._input_width / candidates.prototypes.shape[2]
        return [
            box_mask(logits[i], input_per_prototype, placement, (region.x0, region.y0), tuple(boxes[i]))
            for i in range(len(boxes))
        ]

    def _name(self, class_id: int) -> str:
        return self.class_names[class_id] if class_id < len(self.class_names) else f"class{class_id}"


def _class_names(info: ModelInfo, num_classes: int) -> tuple[str, ...]:
    names = info.class_names()
    if names is None:
        names = dict(enumerate(COCO_NAMES))
    return tuple(names.get(i, f"class{i}") for i in range(num_classes))


def _input_hw(info: ModelInfo, path: Path) -> tuple[int, int]:
    _, channels, height, width = info.input_shape
    if channels not in (3, None) and not isinstance(channels, str):
        raise ModelError(f"{path}: input has {channels} channels, not 3; {EXPECTED_LAYOUTS}")
    if isinstance(height, int) and isinstance(width, int) and height > 0 and width > 0:
        return height, width
    size = info.image_size()
    if size is None:
        raise ModelError(
            f"{path}: input size {info.input_shape} is dynamic and the model has no imgsz metadata; {EXPECTED_LAYOUTS}"
        )
    return size


def load_detector(config: DetectorConfig | Path | str, **overrides: object) -> OnnxDetector:
    """An OnnxDetector for ``config`` (or a model path), with any DetectorConfig fields overridden.

    Logs one line naming the model, its family and the execution provider in use.
    """
    if isinstance(config, DetectorConfig):
        config = DetectorConfig.model_validate({**config.model_dump(), **overrides})
    else:
        config = DetectorConfig.model_validate({**overrides, "model": str(config)})
    if not config.model:
        raise ModelError(f"no model configured (detector.model is empty); {EXPECTED_LAYOUTS}")
    path = Path(config.model)
    session, provider = open_session(path, config.threads, config.providers)
    info = model_info(session, path)
    height, width = _input_hw(info, path)
    adapter = recognise_family(info, path, height, width, config.family)
    names = _class_names(info, adapter.num_classes)
    log.info(
        "detector %s: %s %dx%d on %s, %d thread(s)",
        path.name, adapter.family.value, width, height, provider, config.threads,
    )  # fmt: skip
    return OnnxDetector(session, info, adapter, config, provider, height, width, names)
