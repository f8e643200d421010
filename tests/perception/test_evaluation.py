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


def _mean_over_alphas(low: float, high: float) -> float:
    """A HOTA figure whose value is ``low`` at the 13 thresholds 0.05-0.65 and ``high`` at the 6 from 0.70."""
    return (13 * low + 6 * high) / 19


def _worked_sequence() -> tuple[np.ndarray, np.ndarray]:
    """Three animals and six predicted ids over 7 frames, every HOTA term worked by hand below.

    Truth: g1 on frames 1-5, g2 on 2-5, g3 on 6. Predictions: p5 on g1 for frames 2-5 (IoU 1); p6 on g2 for
    frames 2-3 at IoU 2/3 (4 px to the side) and far from everything on frame 4; p8 on g2 for frames 4-5;
    p9 far off on frame 2; p10 on g3; p11 alone on frame 7. Frame 1 has no prediction, frame 7 no truth.
    """
    truth = rows(
        *[(f, 1, 0, 10, 20, 40, 1) for f in range(1, 6)],
        *[(f, 2, 100, 10, 20, 40, 1) for f in range(2, 6)],
        (6, 3, 200, 10, 20, 40, 1),
    )
    prediction = rows(
        *[(f, 5, 0, 10, 20, 40, 1) for f in range(2, 6)],
        (2, 6, 104, 10, 20, 40, 1),
        (3, 6, 104, 10, 20, 40, 1),
        (4, 6, 400, 10, 20, 40, 1),
        (4, 8, 100, 10, 20, 40, 1),
        (5, 8, 100, 10, 20, 40, 1),
        (2, 9, 300, 10, 20, 40, 1),
        (6, 10, 200, 10, 20, 40, 1),
        (7, 11, 500, 10, 20, 40, 1),
    )
    return truth, prediction


def test_every_hota_term_of_a_hand_worked_sequence():
    metrics = evaluate_arrays(*_worked_sequence())
    # 10 true and 12 predicted boxes. Up to alpha 0.65 the IoU-2/3 matches count: 9 TP, 1 FN, 3 FP; from 0.70
    # they do not: 7 TP, 3 FN, 5 FP.
    assert metrics.detre == pytest.approx(_mean_over_alphas(9 / 10, 7 / 10), abs=1e-12)
    assert metrics.detpr == pytest.approx(_mean_over_alphas(9 / 12, 7 / 12), abs=1e-12)
    assert metrics.deta == pytest.approx(_mean_over_alphas(9 / 13, 7 / 15), abs=1e-12)
    # Per id pair, matches m over the pair's union (g + p - m boxes of the two ids), summed m^2/union over TP:
    # g1-p5 16/5, g2-p6 4/5 (low alphas only), g2-p8 4/4, g3-p10 1/1.
    assa_low, assa_high = (16 / 5 + 4 / 5 + 1 + 1) / 9, (16 / 5 + 1 + 1) / 7
    assert metrics.assa == pytest.approx(_mean_over_alphas(assa_low, assa_high), abs=1e-12)
    # Recall over each true id's boxes (5, 4, 1), precision over each predicted id's (4, 3, 2, 1).
    assert metrics.assre == pytest.approx(_mean_over_alphas((16 / 5 + 1 + 1 + 1) / 9, (16 / 5 + 1 + 1) / 7), abs=1e-12)
    assert metrics.asspr == pytest.approx(_mean_over_alphas((4 + 4 / 3 + 2 + 1) / 9, (4 + 2 + 1) / 7), abs=1e-12)
    # Mean IoU of the TPs: (7 + 2 x 2/3) / 9 low, 1 high.
    assert metrics.loca == pytest.approx(_mean_over_alphas((7 + 4 / 3) / 9, 1.0), abs=1e-12)
    hota = _mean_over_alphas(np.sqrt(9 / 13 * assa_low), np.sqrt(7 / 15 * assa_high))
    assert metrics.hota == pytest.approx(hota, abs=1e-12)


def test_a_single_match_at_iou_exactly_half_counts_up_to_alpha_one_half():
    truth = rows((1, 1, 0, 0, 10, 10, 1))
    half = rows((1, 2, 0, 0, 10, 20, 1))  # 100 / 200
    metrics = evaluate_arrays(truth, half)
    # Matched at the 10 thresholds 0.05-0.50, not at the 9 above: one TP there, an FN and an FP elsewhere.
    assert metrics.deta == pytest.approx(10 / 19, abs=1e-12)
    assert (metrics.detre, metrics.detpr) == (pytest.approx(10 / 19, abs=1e-12), pytest.approx(10 / 19, abs=1e-12))
    # Where it matches, its ids agree on their one box: association 1. Where nothing matches it is 0.
    for name in ("assa", "assre", "asspr"):
        assert getattr(metrics, name) == pytest.approx(10 / 19, abs=1e-12), name
    # Localisation is 0.5 where matched and 1 by convention where no box is.
    assert metrics.loca == pytest.approx((10 * 0.5 + 9 * 1.0) / 19, abs=1e-13)
    assert metrics.hota == pytest.approx(10 / 19, abs=1e-12)


def test_truth_without_predictions_is_all_missed():
    metrics = evaluate_arrays(rows(*walk(1, 0, range(1, 4))), np.zeros((0, 10)))
    assert (metrics.hota, metrics.deta, metrics.assa, metrics.detre, metrics.detpr) == (0, 0, 0, 0, 0)
    assert metrics.loca == 1.0


def _write_sequences(root: Path, sequences: dict[str, tuple[np.ndarray, np.ndarray]]) -> tuple[Path, Path]:
    for name, (truth, prediction) in sequences.items():
        (root / "gt" / name / "gt").mkdir(parents=True)
        np.savetxt(root / "gt" / name / "gt" / "gt.txt", truth[:, :9], fmt="%g", delimiter=",")
        np.savetxt(root / f"{name}.txt", prediction, fmt="%g", delimiter=",")
    return root / "gt", root


def test_pooled_hota_adds_counts_and_weights_association_by_true_positives(tmp_path):
    worked = _worked_sequence()
    # Beside the worked sequence: one with a single IoU-1/2 match, and one whose truth nobody predicted.
    single = (rows((1, 1, 0, 0, 10, 10, 1)), rows((1, 2, 0, 0, 10, 20, 1)))
    missed = (rows(*walk(1, 0, range(1, 4))), rows((9, 1, 900, 900, 5, 5, 1)))
    report = evaluate_paths(*_write_sequences(tmp_path, {"a": worked, "b": single, "c": missed}))
    pooled = report.overall
    # Low alphas up to 0.50: worked 9 TP 1 FN 3 FP, single 1 TP, missed 3 FN 1 FP. 0.55-0.65: the single match
    # is an FN and an FP. From 0.70: worked 7 / 3 / 5.
    tp = np.array([10] * 10 + [9] * 3 + [7] * 6)
    fn = np.array([4] * 10 + [5] * 3 + [7] * 6)
    fp = np.array([4] * 10 + [5] * 3 + [7] * 6)
    assert pooled.deta == pytest.approx(float(np.mean(tp / (tp + fn + fp))), abs=1e-12)
    assert pooled.detre == pytest.approx(float(np.mean(tp / (tp + fn))), abs=1e-12)
    # Association and localisation: each sequence's value weighted by its TP at that alpha.
    assa_low, assa_high = (16 / 5 + 4 / 5 + 1 + 1) / 9, (16 / 5 + 1 + 1) / 7
    assa = np.array([(9 * assa_low + 1) / 10] * 10 + [assa_low] * 3 + [assa_high] * 6)
    assert pooled.assa == pytest.approx(float(assa.mean()), abs=1e-12)
    assre_low, asspr_low = (16 / 5 + 3) / 9, (4 + 4 / 3 + 3) / 9
    assre = np.array([(9 * assre_low + 1) / 10] * 10 + [assre_low] * 3 + [(16 / 5 + 2) / 7] * 6)
    asspr = np.array([(9 * asspr_low + 1) / 10] * 10 + [asspr_low] * 3 + [1.0] * 6)
    assert pooled.assre == pytest.approx(float(assre.mean()), abs=1e-12)
    assert pooled.asspr == pytest.approx(float(asspr.mean()), abs=1e-12)
    loca_low = (7 + 4 / 3) / 9
    loca = np.array([(9 * loca_low + 0.5) / 10] * 10 + [loca_low] * 3 + [1.0] * 6)
    assert pooled.loca == pytest.approx(float(loca.mean()), abs=1e-12)


def test_pooling_one_match_with_nothing_keeps_its_association(tmp_path):
    single = (rows((1, 1, 0, 0, 10, 10, 1)), rows((1, 2, 0, 0, 10, 20, 1)))
    missed = (rows(*walk(1, 0, range(1, 4))), rows((9, 1, 900, 900, 5, 5, 1)))
    unseen = (rows(*walk(1, 0, range(1, 3))), np.zeros((0, 10)))
    pooled = evaluate_paths(*_write_sequences(tmp_path, {"a": single, "b": missed, "c": unseen})).overall
    # To alpha 0.50: 1 TP, 3 + 2 FN (the missed and the unseen truth), 1 FP; above it nothing matches.
    assert pooled.deta == pytest.approx(10 / 19 * 1 / (1 + 5 + 1), abs=1e-12)
    assert pooled.detre == pytest.approx(10 / 19 * 1 / 6, abs=1e-12)
    # One TP in all (at the 10 thresholds to 0.50): its association, 1, is the pooled one there.
    assert pooled.assa == pytest.approx(10 / 19, abs=1e-12)
    assert pooled.loca == pytest.approx((10 * 0.5 + 9) / 19, abs=1e-13)
