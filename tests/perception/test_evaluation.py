"""perception.evaluation against the published motmetrics and TrackEval figures, and hand-worked cases."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import motmetrics
import numpy as np
import pytest

from perception.evaluation import EvaluationError, SequenceMetrics, evaluate_arrays, evaluate_files, evaluate_paths
from perception.motio import MotFormatError
from tests.helpers import shared_file

MOTMETRICS_DATA = Path(motmetrics.__file__).parent / "data"

# motmetrics 1.4.0 tests/test_metrics.py::test_motchallenge_files and TrackEval 1.3.0 (MOT15 mode).
PUBLISHED = {
    "TUD-Campus": dict(mota=0.5265, idf1=0.5577, idp=0.7297, idr=0.4513, fp=13, fn=150, idsw=7, mt=1, ml=1,
                       motp_iou=1 - 0.277201, hota=0.3914),
    "TUD-Stadtmitte": dict(mota=0.5640, idf1=0.6446, idp=0.8198, idr=0.5311, fp=45, fn=452, idsw=7, mt=5, ml=1,
                           motp_iou=1 - 0.345904, hota=0.3978),
}  # fmt: skip


def hypotheses(sequence: str) -> Path:
    path = MOTMETRICS_DATA / sequence / "test.txt"
    if not path.is_file():
        pytest.skip(f"motmetrics package data {path} is absent")
    return path


def rows(*entries) -> np.ndarray:
    """MOT rows ``frame, id, x, y, w, h, confidence`` padded to ten columns like read_mot."""
    table = np.asarray(entries, dtype=np.float64).reshape(-1, 7)
    return np.hstack([table, -np.ones((len(table), 3))])


def walk(track_id: int, x: float, frames: range, confidence: float = 1) -> list[tuple]:
    return [(f, track_id, x, 10.0, 20.0, 40.0, confidence) for f in frames]


@pytest.mark.parametrize("sequence", sorted(PUBLISHED))
def test_tud_sequences_reproduce_motmetrics_and_trackeval(sequence):
    metrics = evaluate_files(shared_file(f"mot/gt/{sequence}/gt/gt.txt"), hypotheses(sequence))
    expected = PUBLISHED[sequence]
    for name in ("fp", "fn", "idsw", "mt", "ml"):
        assert getattr(metrics, name) == expected[name], name
    for name in ("mota", "idf1", "idp", "idr", "hota"):
        assert round(getattr(metrics, name), 4) == expected[name], name
    assert metrics.motp_iou == pytest.approx(expected["motp_iou"], abs=1e-6)


def test_tud_pooled_and_mean_over_a_motchallenge_folder(tmp_path):
    gt_root = shared_file("mot/gt")
    for sequence in PUBLISHED:
        (tmp_path / f"{sequence}.txt").write_bytes(hypotheses(sequence).read_bytes())
    report = evaluate_paths(gt_root, tmp_path)
    assert list(report.sequences) == ["TUD-Campus", "TUD-Stadtmitte"]
    # motmetrics' own OVERALL row for these two sequences.
    assert (report.overall.fp, report.overall.fn, report.overall.idsw) == (58, 602, 14)
    assert report.overall.mota == pytest.approx(0.555116, abs=1e-6)
    assert report.overall.idf1 == pytest.approx(0.624296, abs=1e-6)
    assert report.mean.mota == pytest.approx((0.526462 + 0.564014) / 2, abs=1e-6)
    assert report.mean.hota == pytest.approx((0.3914 + 0.3978) / 2, abs=1e-4)
    assert report.mean.num_sequences == 2
    assert set(report.to_dict()) == {"TUD-Campus", "TUD-Stadtmitte", "overall", "mean"}


def test_pooling_a_sequence_with_itself_keeps_every_rate(tmp_path):
    gt = shared_file("mot/gt/TUD-Campus/gt/gt.txt")
    for name in ("a", "b"):
        (tmp_path / "gt" / name).mkdir(parents=True)
        (tmp_path / "gt" / name / "gt.txt").write_bytes(gt.read_bytes())
        (tmp_path / f"{name}.txt").write_bytes(hypotheses("TUD-Campus").read_bytes())
    report = evaluate_paths(tmp_path / "gt", tmp_path)
    single = report.sequences["a"]
    for name in ("mota", "idf1", "hota", "deta", "assa", "motp_iou"):
        assert getattr(report.overall, name) == pytest.approx(getattr(single, name), abs=1e-9), name
    assert report.overall.fp == 2 * single.fp


def test_render_output_folder_is_one_sequence_named_after_it(tmp_path):
    render = tmp_path / "herd_crossing"
    (render / "gt").mkdir(parents=True)
    # The simulator's layout and columns: frame,id,x,y,w,h,1,class,visibility.
    lines = [f"{f},{i},{10 * i + f},{20},{8},{6},1,22,1.0" for f in range(1, 6) for i in (1, 2)]
    (render / "gt" / "gt.txt").write_text("\n".join(lines) + "\n")
    preds = tmp_path / "pred"
    preds.mkdir()
    (preds / "herd_crossing.txt").write_text("\n".join(lines[::2]) + "\n")
    report = evaluate_paths(render, preds)
    assert list(report.sequences) == ["herd_crossing"]
    metrics = report.sequences["herd_crossing"]
    assert (metrics.num_gt, metrics.fn, metrics.fp, metrics.mt, metrics.ml) == (10, 5, 0, 1, 1)
    assert metrics.idf1 == pytest.approx(2 * 5 / (10 + 5))


def test_perfect_tracking_scores_one():
    truth = rows(*walk(1, 0, range(1, 11)), *walk(2, 100, range(3, 9)))
    metrics = evaluate_arrays(truth, truth.copy())
    assert isinstance(metrics, SequenceMetrics)
    assert (metrics.fp, metrics.fn, metrics.idsw, metrics.mt, metrics.ml) == (0, 0, 0, 2, 0)
    for name in ("mota", "idf1", "motp_iou", "hota", "deta", "assa"):
        assert getattr(metrics, name) == pytest.approx(1.0), name
    assert (metrics.num_frames, metrics.num_gt) == (10, 16)


def test_identity_swap_halves_idf1_and_leaves_a_third_of_association():
    truth = rows(*walk(1, 0, range(1, 11)), *walk(2, 100, range(1, 11)))
    swapped = truth.copy()
    late = swapped[:, 0] > 5
    swapped[late, 1] = 3 - swapped[late, 1]
    metrics = evaluate_arrays(truth, swapped)
    assert metrics.idsw == 2
    assert metrics.mota == pytest.approx(1 - 2 / 20)
    assert metrics.idf1 == pytest.approx(0.5)
    # Every GT/pred id pair is matched 5 times out of 10 + 10 - 5 detections: AssA = 1/3.
    assert metrics.deta == pytest.approx(1.0)
    assert metrics.assa == pytest.approx(1 / 3)
    assert metrics.hota == pytest.approx(np.sqrt(1 / 3))


def test_ignored_ground_truth_is_dropped_so_a_box_on_it_is_a_false_positive():
    kept = walk(1, 0, range(1, 6))
    ignored = walk(2, 100, range(1, 6), confidence=0)
    prediction = rows(*kept, *ignored)
    metrics = evaluate_arrays(rows(*kept, *ignored), prediction)
    assert (metrics.num_gt, metrics.fn, metrics.fp) == (5, 0, 5)
    assert metrics == evaluate_arrays(rows(*kept), prediction)


def test_lenient_iou_threshold_matches_loose_boxes():
    truth = rows((1, 1, 0, 0, 10, 10, 1))
    loose = rows((1, 7, 5, 0, 10, 10, 1))  # IoU 50 / 150 = 1/3
    strict = evaluate_arrays(truth, loose, iou_threshold=0.5)
    lenient = evaluate_arrays(truth, loose, iou_threshold=0.1)
    assert (strict.fp, strict.fn, strict.mota) == (1, 1, -1.0)
    assert (lenient.fp, lenient.fn, lenient.mota) == (0, 0, 1.0)
    assert lenient.motp_iou == pytest.approx(1 / 3)


def test_empty_predictions_miss_everything():
    metrics = evaluate_arrays(rows(*walk(1, 0, range(1, 4))), np.zeros((0, 10)))
    assert (metrics.fn, metrics.fp, metrics.hota, metrics.mota) == (3, 0, 0.0, 0.0)
    assert np.isnan(metrics.motp_iou)


def test_repeated_id_in_a_frame_is_rejected():
    truth = rows(*walk(1, 0, range(1, 3)))
    twice = rows((1, 4, 0, 0, 5, 5, 1), (1, 4, 50, 0, 5, 5, 1))
    with pytest.raises(EvaluationError, match="predictions: frame 1 has id 4 more than once"):
        evaluate_arrays(truth, twice)


def test_threshold_outside_unit_interval_is_rejected():
    truth = rows(*walk(1, 0, range(1, 3)))
    with pytest.raises(EvaluationError, match="iou_threshold"):
        evaluate_arrays(truth, truth, iou_threshold=0)


def test_malformed_line_names_file_and_line(tmp_path):
    bad = tmp_path / "pred.txt"
    bad.write_text("1,1,0,0,10,10,1\n2,1,0,zero,10,10,1\n")
    with pytest.raises(MotFormatError, match=rf"^{bad}:2: non-numeric"):
        evaluate_files(shared_file("mot/gt/TUD-Campus/gt/gt.txt"), bad)


def test_missing_file_names_the_path(tmp_path):
    with pytest.raises(FileNotFoundError, match="missing.txt"):
        evaluate_files(shared_file("mot/gt/TUD-Campus/gt/gt.txt"), tmp_path / "missing.txt")


def test_sequence_without_predictions_is_an_error(tmp_path):
    (tmp_path / "TUD-Campus.txt").write_bytes(hypotheses("TUD-Campus").read_bytes())
    with pytest.raises(FileNotFoundError, match=r"TUD-Stadtmitte\.txt: no predictions"):
        evaluate_paths(shared_file("mot/gt"), tmp_path)


def _python(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)


IOU_OF_HALF_OVERLAP = (
    "import numpy as np\n"
    "from motmetrics.distances import iou_matrix\n"
    "print(iou_matrix(np.array([[0, 0, 10, 10]]), np.array([[5, 0, 10, 10]]), max_iou=1.0)[0, 0])\n"
)


def test_motmetrics_iou_distance_works_once_evaluation_is_imported():
    result = _python("import perception.evaluation\n" + IOU_OF_HALF_OVERLAP)
    assert result.returncode == 0, result.stderr
    assert float(result.stdout) == pytest.approx(1 - 1 / 3)


@pytest.mark.skipif(np.lib.NumpyVersion(np.__version__) < "2.0.0", reason="NumPy 1.x still has np.asfarray")
def test_motmetrics_iou_distance_needs_the_shim_on_numpy_2():
    result = _python(IOU_OF_HALF_OVERLAP)
    assert result.returncode != 0
    assert "asfarray" in result.stderr
