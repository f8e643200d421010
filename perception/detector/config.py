"""Detector settings."""

from __future__ import annotations

from enum import Enum

from pydantic import Field

from perception.configuration import StrictModel


class ModelFamily(str, Enum):
    """How a model's outputs are laid out; ``auto`` recognises it from the model."""

    AUTO = "auto"
    ULTRALYTICS_DETECT = "ultralytics-detect"
    ULTRALYTICS_SEGMENT = "ultralytics-segment"
    YOLOX = "yolox"


class DetectorConfig(StrictModel):
    model: str = Field(
        "../shared/models/yolox-nano-416.onnx",
        description="path to the ONNX model; empty means none configured. The default is the shared COCO model "
        "beside the project (as seen from its root): of the shared models the best on the real 4K zebra frames "
        "(recall 0.92) and the fastest on CPU",
    )
    family: ModelFamily = Field(
        ModelFamily.AUTO, description="output layout: auto, ultralytics-detect, ultralytics-segment or yolox"
    )
    slice_size: int = Field(640, ge=64, le=4096, description="sliced-inference tile size in pixels")
    slice_overlap: float = Field(0.2, ge=0.0, lt=1.0, description="overlap ratio between tiles")
    full_frame_pass: bool = Field(False, description="also run one letterboxed pass on the whole frame")
    score_threshold: float = Field(0.25, ge=0.0, le=1.0, description="minimum detection score")
    nms_iou: float = Field(0.5, gt=0.0, le=1.0, description="IoU for class-aware NMS")
    merge_ios: float = Field(
        0.5,
        gt=0.0,
        le=1.0,
        description="a view cut by a slice border is merged with another slice's view of the same animal when their "
        "parts inside both slices overlap by this intersection over the smaller part",
    )
    refine_native: bool = Field(
        True,
        description="sliced scans look again at each detection in a window of the model's input size centred on "
        "it, and take that view's box where it is tighter (on the 21 real frames, yolox-nano-416: recall 0.908 to "
        "0.919, precision 0.965 to 0.992, frame 20 11 to 12 of 13 zebras; yolov8n-seg-320: precision 0.943 to "
        "0.965; yolo11n-320: recall 0.864 to 0.857); no effect when slices are no larger than the input",
    )
    refine_min_iou: float = Field(
        0.3,
        gt=0.0,
        le=1.0,
        description="a native-scale view replaces a sliced detection's box when their IoU is at least this (the "
        "shadow a shrunk slice takes in leaves the whole-animal box at IoU 0.4 with it)",
    )
    class_filter: tuple[int, ...] = Field(
        (20, 22, 23), description="COCO class ids kept (elephant, zebra, giraffe); empty keeps all"
    )
    edge_margin: float = Field(
        2.0,
        ge=0.0,
        le=64.0,
        description="model-input pixels from an inner window side within which a box is at_window_edge "
        "(a window shrunk to the input by half has twice this margin in frame pixels)",
    )
    max_batch: int = Field(8, ge=1, le=64, description="most windows per inference call on dynamic-batch models")
    threads: int = Field(1, ge=1, le=64, description="onnxruntime intra-op threads")
    concurrent_runs: int = Field(
        2,
        ge=1,
        le=16,
        description="inference calls run at once when one request has several (a sliced scan); each uses "
        "`threads` threads, so 2 x 1 thread puts a 4K scan on two cores without slowing single windows "
        "(4K: 490 ms against 584 with 2 intra-op threads and 906 with one)",
    )
    providers: tuple[str, ...] = Field(
        ("TensorrtExecutionProvider", "CUDAExecutionProvider", "CPUExecutionProvider"),
        min_length=1,
        description="onnxruntime execution providers tried in order",
    )
