"""Acceptance on the 21 real 4K WildLive frames with the YOLOv8n-seg model at one window per frame."""

import cv2

from autonomy.cli import main
from perception.detector import DetectorConfig, load_detector
from perception.motio import read_mot
from perception.tracker.association import box_iou
from tests.helpers import shared_file


def test_real_zebras_are_confirmed_early_and_keep_their_ids(tmp_path):
    frames = shared_file("data/wildlive-dji0117/frames")
    model = shared_file("models/yolov8n-seg-320-fp32.onnx")
    # The synchronous pipeline: every frame's window is detected and applied on that frame.
    assert main(["track", str(frames), "--model", str(model), "--windows", "1", "--sync", "--out", str(tmp_path)]) == 0
    rows = read_mot(tmp_path / "tracks.txt")
    confident_by_3 = set(rows[rows[:, 0] == 3, 1].astype(int))
    assert len(confident_by_3) >= 11

    detector = load_detector(DetectorConfig(model=str(model)))
    last = detector.detect_sliced(cv2.imread(str(frames / "000021.jpg")))
    kept = 0
    for row in rows[rows[:, 0] == 21]:
        if int(row[1]) in confident_by_3:
            box = (row[2], row[3], row[2] + row[4], row[3] + row[5])
            kept += max((box_iou(box, d.box) for d in last), default=0.0) >= 0.5
    assert kept >= 10
