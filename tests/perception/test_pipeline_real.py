"""The threaded pipeline on the 21 real 4K WildLive frames with the YOLOv8n-seg model, detections two frames
late, scored against the project's ground truth of their zebras."""

import numpy as np

from perception.detector import DetectorConfig, load_detector
from perception.frames import FolderSource
from perception.pipeline import PipelineConfig, TrackingPipeline
from tests.helpers import animals_kept_by_one_id, animals_of_each_track, shared_file, truth_ids_of_tracks
from tests.perception.test_tracker_real import zebra_truth


def test_real_zebras_tracked_with_late_detections_keep_their_ids():
    frames = shared_file("data/wildlive-dji0117/frames")
    model = shared_file("models/yolov8n-seg-320-fp32.onnx")
    detector = load_detector(DetectorConfig(model=str(model)))
    pipeline = TrackingPipeline(
        detector, None, PipelineConfig(deterministic=True, detection_lag_frames=2, detect_every_frames=1)
    )
    rows = [
        (result.index, t.track_id, t.box[0], t.box[1], t.box[2] - t.box[0], t.box[3] - t.box[1])
        for result in pipeline.run(FolderSource(frames))
        for t in result.tracks
        if t.confident
    ]
    assert pipeline.stats.applied_lags[1:] == [2] * 18
    paired = truth_ids_of_tracks(zebra_truth(), np.array(rows))
    # The synchronous acceptance asks for 11 zebras by frame 3; here frame 3's detections land on frame 5.
    assert len(paired[5]) >= 11
    on_two = {track: zebras for track, zebras in animals_of_each_track(paired).items() if len(zebras) > 1}
    assert on_two == {}, "a track id moved from one zebra to another"
    assert len(animals_kept_by_one_id(paired, range(5, 22))) >= 10
