"""The threaded pipeline on the 21 real 4K WildLive frames with the YOLOv8n-seg model, detections two frames late."""

import cv2

from perception.detector import DetectorConfig, load_detector
from perception.frames import FolderSource
from perception.pipeline import PipelineConfig, TrackingPipeline
from perception.tracker.association import box_iou
from tests.helpers import shared_file


def test_real_zebras_tracked_with_late_detections_keep_their_ids():
    frames = shared_file("data/wildlive-dji0117/frames")
    model = shared_file("models/yolov8n-seg-320-fp32.onnx")
    detector = load_detector(DetectorConfig(model=str(model)))
    pipeline = TrackingPipeline(detector, None, PipelineConfig(deterministic=True, detection_lag_frames=2))
    confident = {}
    for result in pipeline.run(FolderSource(frames)):
        confident[result.index] = {t.track_id: t.box for t in result.tracks if t.confident}
    assert pipeline.stats.applied_lags[1:] == [2] * 18
    # The synchronous acceptance asks for 11 confident zebras by frame 3; here frame 3's detections land on frame 5.
    assert len(confident[5]) >= 11
    last = detector.detect_sliced(cv2.imread(str(frames / "000021.jpg")))
    kept = sum(
        max((box_iou(box, d.box) for d in last), default=0.0) >= 0.5
        for track_id, box in confident[21].items()
        if track_id in confident[5]
    )
    assert kept >= 10
