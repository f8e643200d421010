"""Behaviour of the baseline trackers on small hand-built scenes."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from perception.baselines import (
    BASELINES,
    ByteTrackTracker,
    OcSortTracker,
    SortTracker,
    make_baseline,
    run_on_detection_rows,
)
from perception.baselines.assignment import capped_min_assignment, gated_max_assignment
from perception.baselines.geometry import iou, iou_inclusive

EMPTY = np.zeros((0, 5))


def box(x: float, y: float, score: float = 0.9, w: float = 40.0, h: float = 80.0) -> list[float]:
    return [x, y, x + w, y + h, score]


def walk(frame: int, score: float = 0.9) -> np.ndarray:
    """One object moving 3 px right per frame."""
    return np.array([box(100 + 3 * frame, 50, score)])


# --- factory and defaults ---------------------------------------------------------------


def test_baseline_names_and_classes():
    assert BASELINES == ("sort", "bytetrack", "ocsort")
    assert isinstance(make_baseline("sort"), SortTracker)
    assert isinstance(make_baseline("bytetrack"), ByteTrackTracker)
    assert isinstance(make_baseline("ocsort"), OcSortTracker)


def test_unknown_name_and_unknown_override_are_refused():
    with pytest.raises(ValueError, match="sort, bytetrack, ocsort"):
        make_baseline("deepsort")
    with pytest.raises(ValueError, match="track_buffer"):
        make_baseline("sort", track_buffer=30)


def test_defaults_are_the_reference_ones():
    sort = make_baseline("sort")
    assert (sort.max_age, sort.min_hits, sort.iou_threshold) == (1, 3, 0.3)
    byte = make_baseline("bytetrack")
    assert byte.track_thresh == 0.6
    assert byte.max_time_lost == 30
    assert byte.match_thresh == 0.9
    assert byte.new_track_thresh == pytest.approx(0.7)
    assert (byte.low_score_thresh, byte.second_match_thresh, byte.unconfirmed_match_thresh) == (0.1, 0.5, 0.7)
    assert byte.fuse_score
    oc = make_baseline("ocsort")
    assert (oc.det_thresh, oc.max_age, oc.min_hits, oc.iou_threshold, oc.delta_t, oc.inertia) == (
        0.6, 30, 3, 0.3, 3, 0.2
    )  # fmt: skip


def test_overrides_reach_the_tracker_and_are_validated():
    assert make_baseline("sort", max_age=5).max_age == 5
    assert make_baseline("bytetrack", track_buffer=30, frame_rate=60).max_time_lost == 60
    with pytest.raises(ValueError, match="iou_threshold"):
        make_baseline("sort", iou_threshold=1.5)
    with pytest.raises(ValueError, match="low_score_thresh < track_thresh"):
        make_baseline("bytetrack", track_thresh=0.05)
    with pytest.raises(ValueError, match="delta_t"):
        make_baseline("ocsort", delta_t=0)


# --- input handling ---------------------------------------------------------------------


@pytest.mark.parametrize("name", BASELINES)
@pytest.mark.parametrize("empty", [np.zeros((0, 5)), np.zeros((0,)), []])
def test_empty_frames_give_empty_output(name, empty):
    tracker = make_baseline(name)
    out = tracker.update(empty)
    assert out.shape == (0, 5)


@pytest.mark.parametrize("name", BASELINES)
def test_class_column_is_refused_not_multiplied_into_the_score(name):
    with_class = np.array([[10, 10, 50, 90, 0.9, 22]])
    with pytest.raises(ValueError, match=r"\(N, 5\)"):
        make_baseline(name).update(with_class)


@pytest.mark.parametrize("name", BASELINES)
@pytest.mark.parametrize(
    ("bad", "message"),
    [([[10, 10, 10, 90, 0.9]], "x2 > x1"), ([[10, 10, 50, np.nan, 0.9]], "non-finite")],
)
def test_malformed_detections_are_refused(name, bad, message):
    with pytest.raises(ValueError, match=message):
        make_baseline(name).update(np.array(bad))


# --- ids ---------------------------------------------------------------------------------


@pytest.mark.parametrize("name", BASELINES)
def test_ids_are_counted_per_instance(name):
    first, second = make_baseline(name), make_baseline(name)
    two = np.array([box(100, 50), box(400, 50)])
    for _ in range(5):
        first.update(two)
    out = second.update(two[:1])
    assert out[:, 4].tolist() == [1]
    assert sorted(first.update(two)[:, 4].tolist()) == [1, 2]


# --- SORT ---------------------------------------------------------------------------------


def test_sort_reports_the_filtered_box_not_the_detection():
    tracker = SortTracker()
    rng = np.random.default_rng(0)
    outputs, detections = [], []
    for frame in range(1, 15):
        det = walk(frame)
        det[0, :4] += rng.normal(0, 2.0, 4)
        detections.append(det[0, :4])
        outputs.append(tracker.update(det)[0, :4])
    np.testing.assert_allclose(outputs[0], detections[0])  # the state starts at the first detection
    later = np.abs(np.array(outputs[5:]) - np.array(detections[5:]))
    assert later.max() > 0.01, "SORT smooths: its box is the Kalman state, not the raw detection"
    assert later.max() < 10.0


def test_sort_min_hits_after_the_first_frames():
    tracker = SortTracker()
    for frame in range(1, 10):
        tracker.update(EMPTY)
    seen = []
    for frame in range(10, 16):
        seen.append(len(tracker.update(walk(frame))))
    # born at frame 10, its 3rd consecutive match is frame 13
    assert seen == [0, 0, 0, 1, 1, 1]


def test_sort_shows_every_track_in_the_first_min_hits_frames():
    tracker = SortTracker()
    assert len(tracker.update(walk(1))) == 1
    assert len(tracker.update(walk(2))) == 1


def test_sort_drops_a_track_missing_for_more_than_max_age_frames():
    tracker = SortTracker()
    for frame in range(1, 6):
        (track_id,) = tracker.update(walk(frame))[:, 4]
    assert len(tracker.update(EMPTY)) == 0  # missed: not reported, still alive
    for frame in range(7, 10):
        out = tracker.update(walk(frame))
    assert out[:, 4].tolist() == [track_id]
    tracker.update(EMPTY)
    tracker.update(EMPTY)  # two misses > max_age=1
    for frame in range(12, 16):
        out = tracker.update(walk(frame))
    assert out[:, 4].tolist() == [track_id + 1]


# --- ByteTrack ----------------------------------------------------------------------------


def test_bytetrack_new_tracks_need_track_thresh_plus_margin():
    for score, expected in ((0.65, 0), (0.75, 1)):
        tracker = ByteTrackTracker()
        assert len(tracker.update(walk(1, score))) == expected  # frame 1 confirms at once
        tracker = ByteTrackTracker()
        tracker.update(EMPTY)
        tracker.update(walk(2, score))
        assert len(tracker.update(walk(3, score))) == expected


def test_bytetrack_keeps_a_track_through_low_score_detections():
    tracker = ByteTrackTracker()
    for frame in range(1, 5):
        (track_id,) = tracker.update(walk(frame))[:, 4]
    for frame in range(5, 9):
        out = tracker.update_scored(walk(frame, score=0.3))
        assert out[:, 4].tolist() == [track_id]
        assert out[0, 5] == pytest.approx(0.3)  # the score is the detection's, untouched
    # a low-score detection never starts a track
    alone = ByteTrackTracker()
    for frame in range(1, 6):
        assert len(alone.update(walk(frame, score=0.3))) == 0


def test_bytetrack_ignores_scores_at_or_below_the_low_threshold():
    tracker = ByteTrackTracker()
    for frame in range(1, 5):
        tracker.update(walk(frame))
    assert len(tracker.update(walk(5, score=0.1))) == 0


def test_bytetrack_refinds_a_lost_track_within_the_buffer():
    tracker = ByteTrackTracker()
    for frame in range(1, 5):
        (track_id,) = tracker.update(walk(frame))[:, 4]
    for _ in range(10):
        assert len(tracker.update(EMPTY)) == 0
    # lost tracks are predicted with their last velocity, so the object reappears where expected
    assert tracker.update(walk(15))[:, 4].tolist() == [track_id]


def test_bytetrack_forgets_a_track_after_the_buffer():
    tracker = ByteTrackTracker(track_buffer=5)
    static = np.array([box(100, 50)])
    for _ in range(4):
        (track_id,) = tracker.update(static)[:, 4]
    for _ in range(8):
        tracker.update(EMPTY)
    tracker.update(static)
    assert tracker.update(static)[:, 4].tolist() == [track_id + 1]


# --- OC-SORT ------------------------------------------------------------------------------


def test_ocsort_reports_the_last_observation():
    tracker = OcSortTracker()
    rng = np.random.default_rng(1)
    for frame in range(1, 10):
        det = walk(frame)
        det[0, :4] += rng.normal(0, 2.0, 4)
        out = tracker.update(det)
        if frame == 1:  # before its first match a track has only its Kalman state to show
            np.testing.assert_allclose(out[0, :4], det[0, :4], atol=1e-5)
        else:
            np.testing.assert_array_equal(out[0, :4], det[0, :4])


def test_ocsort_ignores_detections_at_or_below_det_thresh():
    # in the first min_hits frames a new track is reported at once
    assert len(OcSortTracker().update(walk(1, score=0.6))) == 0
    assert len(OcSortTracker().update(walk(1, score=0.61))) == 1


def test_ocsort_recovers_a_track_after_a_long_gap():
    tracker = OcSortTracker()
    for frame in range(1, 8):
        (track_id,) = tracker.update(walk(frame))[:, 4]
    for _ in range(20):
        assert len(tracker.update(EMPTY)) == 0
    # a re-found track is reported again after min_hits consecutive matches
    assert len(tracker.update(walk(28))) == 0
    assert len(tracker.update(walk(29))) == 0
    assert tracker.update(walk(30))[:, 4].tolist() == [track_id]


def test_ocsort_recovery_matches_against_the_last_observation():
    """After a gap the prediction drifts; OCR still matches a reappearance at the old place."""
    tracker = OcSortTracker()
    for frame in range(1, 8):
        (track_id,) = tracker.update(np.array([box(100 + 15 * frame, 50)]))[:, 4]
    for _ in range(6):
        tracker.update(EMPTY)
    # the object stopped where it was last seen; the prediction has moved ~90 px on
    for _ in range(3):
        out = tracker.update(np.array([box(100 + 15 * 7, 50)]))
    assert out[:, 4].tolist() == [track_id]


def test_ocsort_deletes_after_max_age():
    tracker = OcSortTracker(max_age=3)
    static = np.array([box(100, 50)])
    for _ in range(5):
        (track_id,) = tracker.update(static)[:, 4]
    for _ in range(5):
        tracker.update(EMPTY)
    for _ in range(4):
        out = tracker.update(static)
    assert out[:, 4].tolist() == [track_id + 1]


# --- running over a detection file --------------------------------------------------------


class _Recorder(SortTracker):
    """SORT that remembers how many detections each update() call got."""

    def __init__(self) -> None:
        super().__init__()
        self.calls: list[int] = []

    def update_scored(self, detections):
        self.calls.append(len(detections))
        return super().update_scored(detections)


def _det_rows(*entries) -> np.ndarray:
    """MOT detection rows ``frame, -1, x, y, w, h, score`` padded to ten columns."""
    table = np.asarray(entries, dtype=np.float64).reshape(-1, 7)
    return np.hstack([table, -np.ones((len(table), 3))])


def test_run_calls_update_on_every_frame_including_empty_ones():
    rows = _det_rows([4, -1, 10, 20, 30, 60, 0.9], [1, -1, 10, 20, 30, 60, 0.9], [1, -1, 200, 20, 30, 60, 0.8])
    recorder = _Recorder()
    out = run_on_detection_rows(recorder, rows)
    assert recorder.calls == [2, 0, 0, 1]
    # frame 1 is within min_hits, so both new tracks are written, as x, y, w, h
    first = out[out[:, 0] == 1]
    np.testing.assert_allclose(first[:, 2:6], [[10, 20, 30, 60], [200, 20, 30, 60]])
    assert first[:, 1].tolist() == [1, 2]
    assert np.all(first[:, 6] == 1)

    longer = _Recorder()
    run_on_detection_rows(longer, rows, last_frame=7)
    assert longer.calls == [2, 0, 0, 1, 0, 0, 0]
    with pytest.raises(ValueError, match="past last_frame"):
        run_on_detection_rows(_Recorder(), rows, last_frame=3)


def test_run_writes_bytetrack_scores():
    rows = _det_rows([1, -1, 10, 20, 30, 60, 0.83])
    out = run_on_detection_rows(ByteTrackTracker(), rows)
    assert out[0, 6] == pytest.approx(0.83)


# --- building blocks ----------------------------------------------------------------------


def test_inclusive_iou_counts_both_edge_pixels():
    a = np.array([[0, 0, 9, 9]])
    b = np.array([[5, 0, 14, 9]])
    # 10x10 boxes overlapping in 5x10 pixels
    assert iou_inclusive(a, b)[0, 0] == pytest.approx(50 / 150)
    assert iou(a, b)[0, 0] == pytest.approx(36 / 126)
    assert iou_inclusive(a, np.array([[20, 20, 30, 30]]))[0, 0] == 0
    assert iou_inclusive(np.zeros((0, 4)), b).shape == (0, 1)


def _brute_force_capped(cost: np.ndarray, max_cost: float) -> float:
    rows, cols = cost.shape
    best = max_cost * (rows + cols) / 2
    for k in range(1, min(rows, cols) + 1):
        for rs in itertools.combinations(range(rows), k):
            for cs in itertools.permutations(range(cols), k):
                total = sum(cost[r, c] for r, c in zip(rs, cs)) + max_cost * (rows + cols - 2 * k) / 2
                best = min(best, total)
    return best


def test_capped_assignment_is_the_optimal_partial_matching():
    rng = np.random.default_rng(3)
    for _ in range(40):
        cost = rng.uniform(0, 1, size=(rng.integers(1, 5), rng.integers(1, 5)))
        result = capped_min_assignment(cost, 0.5)
        matched = sum(cost[r, c] for r, c in result.matches)
        unmatched = len(result.unmatched_rows) + len(result.unmatched_cols)
        assert matched + 0.5 * unmatched / 2 == pytest.approx(_brute_force_capped(cost, 0.5))
        assert all(cost[r, c] <= 0.5 for r, c in result.matches)
        assert len(result.matches) * 2 + unmatched == sum(cost.shape)


def test_gated_assignment_rejects_low_overlap_pairs():
    overlaps = np.array([[0.8, 0.1], [0.6, 0.2]])
    result = gated_max_assignment(overlaps, 0.3)
    # the Hungarian solution pairs row 1 with column 1, whose IoU 0.2 is then rejected
    assert result.matches.tolist() == [[0, 0]]
    assert result.unmatched_rows.tolist() == [1]
    assert result.unmatched_cols.tolist() == [1]


def test_ocsort_reupdate_replays_a_straight_path_through_the_gap():
    """ORU: on re-observation the filter restarts from the frame the track was lost and is
    updated with boxes on the straight line between the two observations, then with the
    observation itself, as if the object had been seen all along."""
    from perception.baselines.geometry import xyxy_to_xysr
    from perception.baselines.kalman import BoxFilter
    from perception.baselines.ocsort import _ReupdatingFilter

    def z(x: float, w: float = 40.0) -> np.ndarray:
        return xyxy_to_xysr(np.array([x, 50.0, x + w, 130.0]))

    start, seen, misses = z(100), [z(104), z(109), z(113)], 4
    final_x, final_w = 160.0, 52.0
    live, oracle = _ReupdatingFilter(start), BoxFilter(start)
    for measurement in seen:
        live.predict()
        live.observe(measurement)
        oracle.predict()
        oracle.update(measurement)
    for _ in range(misses):
        live.predict()
        live.miss()
    live.predict()
    live.observe(z(final_x, final_w))

    gap = misses + 1
    for step in range(1, gap + 1):
        oracle.predict()
        x = 113 + (final_x - 113) * step / gap
        w = 40 + (final_w - 40) * step / gap
        oracle.update(z(x, w))
    oracle.update(z(final_x, final_w))
    np.testing.assert_allclose(live.state, oracle.state, rtol=1e-9)
    np.testing.assert_allclose(live.covariance, oracle.covariance, rtol=1e-9)
