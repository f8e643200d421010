"""The baseline trackers against the reference implementations' published MOT15 figures."""

from __future__ import annotations

import numpy as np
import pytest

from perception.baselines import BASELINES, make_baseline, run_on_detection_rows
from perception.evaluation import evaluate_arrays
from perception.motio import read_mot
from tests.helpers import shared_file

# Issue 5's acceptance table: the original abewley/sort, ifzhang/ByteTrack and noahcao/OC_SORT
# with their default settings on shared/mot/det, scored by motmetrics at IoU 0.5, GT at
# minimum confidence 1.
REFERENCE = {
    ("sort", "TUD-Campus"): (0.627, 0.606),
    ("sort", "TUD-Stadtmitte"): (0.717, 0.735),
    ("bytetrack", "TUD-Campus"): (0.613, 0.713),
    ("bytetrack", "TUD-Stadtmitte"): (0.699, 0.758),
    ("ocsort", "TUD-Campus"): (0.588, 0.692),
    ("ocsort", "TUD-Stadtmitte"): (0.696, 0.739),
}


@pytest.mark.parametrize(("tracker", "sequence"), sorted(REFERENCE))
def test_reproduces_reference_mota_and_idf1(tracker, sequence):
    detections = read_mot(shared_file(f"mot/det/{sequence}/det.txt"))
    ground_truth = read_mot(shared_file(f"mot/gt/{sequence}/gt/gt.txt"))

    predictions = run_on_detection_rows(make_baseline(tracker), detections)
    metrics = evaluate_arrays(ground_truth, predictions, iou_threshold=0.5)

    mota, idf1 = REFERENCE[(tracker, sequence)]
    assert metrics.mota == pytest.approx(mota, abs=0.01)
    assert metrics.idf1 == pytest.approx(idf1, abs=0.01)


@pytest.mark.parametrize("tracker", BASELINES)
def test_output_rows_are_well_formed_mot(tracker):
    detections = read_mot(shared_file("mot/det/TUD-Stadtmitte/det.txt"))

    rows = run_on_detection_rows(make_baseline(tracker), detections)

    assert rows.shape[1] == 10
    assert np.all(np.isfinite(rows))
    assert rows[:, 0].min() >= 1 and rows[:, 0].max() <= detections[:, 0].max()
    assert np.all(rows[:, 1] >= 1) and np.all(rows[:, 1] == np.round(rows[:, 1]))
    assert np.all(rows[:, 4] > 0) and np.all(rows[:, 5] > 0)
    frame_ids = rows[:, :2]
    assert len(np.unique(frame_ids, axis=0)) == len(frame_ids), "an id appears twice in one frame"
    assert np.all(rows[:, 7:] == -1)
