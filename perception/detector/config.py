"""Detector settings."""

from __future__ import annotations

from pydantic import Field

from perception.configuration import StrictModel


class DetectorConfig(StrictModel):
    model: str = Field("", description="path to the ONNX model; empty means none configured")
    slice_size: int = Field(640, ge=64, le=4096, description="sliced-inference tile size in pixels")
    slice_overlap: float = Field(0.2, ge=0.0, lt=1.0, description="overlap ratio between tiles")
    full_frame_pass: bool = Field(False, description="also run one letterboxed pass on the whole frame")
    score_threshold: float = Field(0.25, ge=0.0, le=1.0, description="minimum detection score")
    nms_iou: float = Field(0.5, gt=0.0, le=1.0, description="IoU for class-aware NMS")
    class_filter: tuple[int, ...] = Field(
        (20, 22, 23), description="COCO class ids kept (elephant, zebra, giraffe); empty keeps all"
    )
    threads: int = Field(1, ge=1, le=64, description="onnxruntime intra-op threads")
