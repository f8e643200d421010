import numpy as np

import math

import pytest

from perception.tracker.association import (
    Candidate,
    association,
    body_distance,
    box_iou,
    boxes_meet,
    inside_pairs,
    intersection_over_smaller,
    near_pairs,
    overlap_pairs,
    point_over_area,
)
from perception.types import Detection, Window, WindowKind

FULL = Window(0, 0, 1000, 1000, WindowKind.FULL)


def det(box, mask=None, offset=(0, 0), edge=False, score=0.9):
    return Detection(
        box=box, score=score, class_id=22, class_name="zebra", mask=mask, mask_offset=offset, at_window_edge=edge
    )


def test_poa_counts_points_inside_the_mask():
    mask = np.zeros((20, 20), bool)
    mask[:, :10] = True  # left half only
    d = det((100.0, 100.0, 120.0, 120.0), mask=mask, offset=(100, 100))
    points = np.array([[101, 101], [105, 115], [115, 105], [118, 118], [300, 300]], float)
    assert point_over_area(points, d, FULL) == 2 / 5


def test_poa_uses_the_box_without_a_mask():
    d = det((100.0, 100.0, 120.0, 120.0))
    points = np.array([[101, 101], [119, 119], [121, 110], [99, 110]], float)
    assert point_over_area(points, d, FULL) == 0.5


def test_poa_of_a_window_clipped_detection_counts_only_visible_points():
    window = Window(0, 0, 110, 1000, WindowKind.BORDER)
    d = det((100.0, 100.0, 110.0, 120.0), edge=True)
    points = np.array([[105, 105], [108, 110], [115, 110], [118, 112]], float)  # two are beyond the window
    assert point_over_area(points, d, window) == 1.0
    unclipped = det((100.0, 100.0, 110.0, 120.0), edge=False)
    assert point_over_area(points, unclipped, window) == 0.5


def test_iou_and_overlap_over_smaller():
    a, b = (0.0, 0.0, 10.0, 10.0), (5.0, 0.0, 15.0, 10.0)
    assert box_iou(a, b) == 50 / 150
    assert intersection_over_smaller((0.0, 0.0, 10.0, 10.0), (2.0, 2.0, 4.0, 4.0)) == 1.0
    assert box_iou(a, (20.0, 20.0, 30.0, 30.0)) == 0.0


def test_assignment_is_one_to_one_where_greedy_would_give_one_mask_two_ids():
    # Track A's points are in both detections; it overlaps the big one best. Track B fits only the big one.
    a = Candidate((100.0, 100.0, 200.0, 160.0), np.array([[150, 130], [160, 135], [170, 140]], float))
    b = Candidate((100.0, 100.0, 220.0, 180.0), np.array([[110, 170], [120, 172], [130, 175]], float))
    small = det((140.0, 120.0, 180.0, 150.0))
    big = det((100.0, 100.0, 210.0, 180.0))
    found = association([a, b], [(FULL, small), (FULL, big)], min_poa=0.5, iou_weight=0.5)
    assert sorted(found.pairs) == [(0, 0), (1, 1)]
    # The big box holds the points of both tracks: it is shared; the small one holds only A's.
    assert found.shared == {1}


def test_minimum_poa_and_window_gating():
    track = Candidate((0.0, 0.0, 50.0, 50.0), np.array([[10, 10], [20, 20], [40, 40], [45, 45], [48, 48]], float))
    only_two_inside = det((0.0, 0.0, 25.0, 25.0))
    assert association([track], [(FULL, only_two_inside)], 0.5, 0.5).pairs == []
    three_inside = det((0.0, 0.0, 41.0, 41.0))
    assert association([track], [(FULL, three_inside)], 0.5, 0.5).pairs == [(0, 0)]
    far_window = Window(500, 500, 100, 100, WindowKind.BORDER)
    assert association([track], [(far_window, three_inside)], 0.5, 0.5).pairs == []


def test_between_detections_holding_the_same_share_of_points_the_higher_iou_wins():
    # Both boxes hold all of the track's points; the tight one overlaps its box far better than the loose one.
    track = Candidate((100.0, 100.0, 200.0, 160.0), np.array([[140, 120], [150, 130], [160, 140]], float))
    tight = det((98.0, 102.0, 202.0, 158.0))
    loose = det((130.0, 110.0, 330.0, 290.0))
    assert box_iou(track.box, tight.box) > 0.85
    assert box_iou(track.box, loose.box) < 0.1
    for detections, tight_index in (([tight, loose], 0), ([loose, tight], 1)):
        found = association([track], [(FULL, d) for d in detections], min_poa=0.5, iou_weight=0.5)
        assert found.pairs == [(0, tight_index)]


def test_overlap_measures_are_zero_for_boxes_apart_on_either_axis_and_exact_for_slivers():
    box = (100.0, 200.0, 140.0, 230.0)
    # Side by side (their heights overlap), one above the other (their widths do), and touching edges.
    for other in ((150.0, 205.0, 190.0, 225.0), (105.0, 240.0, 135.0, 260.0), (140.0, 200.0, 180.0, 230.0)):
        assert box_iou(box, other) == 0.0 and box_iou(other, box) == 0.0, other
        assert intersection_over_smaller(box, other) == 0.0 and intersection_over_smaller(other, box) == 0.0
    # Half a pixel of overlap on one axis, then on the other: 0.5 x 30 = 15 px^2 of 1200 + 600.
    sliver_x, sliver_y = (139.5, 200.0, 159.5, 230.0), (100.0, 229.5, 140.0, 244.5)
    assert box_iou(box, sliver_x) == pytest.approx(15.0 / (1200.0 + 600.0 - 15.0))
    assert intersection_over_smaller(box, sliver_x) == pytest.approx(15.0 / 600.0)
    assert box_iou(box, sliver_y) == pytest.approx(20.0 / (1200.0 + 600.0 - 20.0))
    assert intersection_over_smaller(sliver_y, box) == pytest.approx(20.0 / 600.0)


def test_overlap_measures_away_from_the_origin_use_each_boxs_own_sides():
    a, b = (100.0, 300.0, 160.0, 320.0), (130.0, 305.0, 150.0, 345.0)  # 60 x 20 and 20 x 40
    inter = 20.0 * 15.0
    assert box_iou(a, b) == pytest.approx(inter / (1200.0 + 800.0 - inter))
    assert box_iou(b, a) == pytest.approx(inter / (1200.0 + 800.0 - inter))
    assert intersection_over_smaller(a, b) == pytest.approx(inter / 800.0)
    assert intersection_over_smaller(b, a) == pytest.approx(inter / 800.0)


@pytest.mark.parametrize(
    "other, meets",
    [
        ((120.0, 310.0, 140.0, 330.0), True),  # inside
        ((50.0, 310.0, 100.0, 330.0), False),  # left, touching
        ((160.0, 310.0, 200.0, 330.0), False),  # right, touching
        ((120.0, 250.0, 140.0, 300.0), False),  # above, touching
        ((120.0, 320.0, 140.0, 400.0), False),  # below, touching
        ((99.0, 250.0, 101.0, 301.0), True),  # a corner's pixel
        ((0.0, 310.0, 90.0, 330.0), False),  # apart on x only
        ((120.0, 0.0, 140.0, 200.0), False),  # apart on y only
        ((161.0, 321.0, 170.0, 330.0), False),  # apart on both
    ],
)
def test_boxes_meet_only_where_they_share_area(other, meets):
    box = (100.0, 300.0, 160.0, 320.0)
    assert boxes_meet(box, other) is meets and boxes_meet(other, box) is meets


def test_poa_of_a_clipped_detection_counts_points_on_the_windows_near_edges_not_its_far_ones():
    window = Window(100, 200, 300, 100, WindowKind.BORDER)  # x 100-400, y 200-300
    clipped = det((100.0, 200.0, 400.0, 300.0), edge=True)
    # On the left and top edges (inside), on the right and bottom edges (outside), and beyond.
    points = np.array([[100.0, 250.0], [250.0, 200.0], [400.0, 250.0], [250.0, 300.0], [50.0, 250.0], [250.0, 150.0]])
    # Two points visible, both in the box: 1.0; a third visible point outside the box would lower it.
    assert point_over_area(points, clipped, window) == 1.0
    smaller = det((100.0, 200.0, 200.0, 300.0), edge=True)
    assert point_over_area(points, smaller, window) == 0.5
    # No point the window can see: nothing to measure, so no overlap (not a share of nothing).
    assert point_over_area(np.array([[50.0, 250.0], [450.0, 250.0]]), clipped, window) == 0.0
    assert point_over_area(np.array([[250.0, 150.0]]), clipped, window) == 0.0


def test_association_of_nothing_shares_nothing_and_a_track_is_gated_per_window():
    assert association([], [(FULL, det((0.0, 0.0, 10.0, 10.0)))], 0.5, 0.5).shared == set()
    assert association([Candidate((0.0, 0.0, 10.0, 10.0), np.zeros((1, 2)))], [], 0.5, 0.5).shared == set()
    track = Candidate((100.0, 100.0, 150.0, 150.0), np.array([[110.0, 110.0], [120.0, 120.0], [130.0, 130.0]]))
    elsewhere = Window(600, 600, 100, 100, WindowKind.BORDER)
    here = Window(0, 0, 640, 640, WindowKind.BORDER)
    box = (100.0, 100.0, 150.0, 150.0)
    found = association([track], [(elsewhere, det((600.0, 600.0, 650.0, 650.0))), (here, det(box))], 0.5, 0.5)
    assert found.pairs == [(0, 1)]


def test_a_detection_holding_exactly_the_minimum_share_of_points_matches():
    track = Candidate((0.0, 0.0, 50.0, 50.0), np.array([[10.0, 10.0], [20.0, 20.0], [40.0, 40.0], [45.0, 45.0]]))
    half = det((0.0, 0.0, 30.0, 30.0))
    assert association([track], [(FULL, half)], 0.5, 0.5).pairs == [(0, 0)]


def test_body_distance_in_mean_sides_of_the_reference_away_from_the_origin():
    reference = (100.0, 200.0, 140.0, 220.0)  # 40 x 20: mean side 30, area 800
    assert body_distance((130.0, 210.0, 170.0, 230.0), reference) == pytest.approx(math.hypot(30.0, 10.0) / 30.0)
    assert body_distance((100.0, 240.0, 140.0, 260.0), reference) == pytest.approx(40.0 / 30.0)
    assert body_distance(reference, reference) == 0.0
    # Within a factor of two of the reference's area, both ends included; beyond it, another animal.
    assert body_distance((100.0, 200.0, 120.0, 220.0), reference) == pytest.approx(10.0 / 30.0)  # half
    assert body_distance((100.0, 200.0, 180.0, 220.0), reference) == pytest.approx(20.0 / 30.0)  # double
    assert body_distance((100.0, 200.0, 119.0, 220.0), reference) == math.inf
    assert body_distance((100.0, 200.0, 181.0, 220.0), reference) == math.inf
    # A reference under a pixel is still a size; one without width or height has none.
    assert body_distance((0.5, 0.0, 1.0, 0.5), (0.0, 0.0, 0.5, 0.5)) == pytest.approx(1.0)
    assert body_distance((0.0, 0.0, 10.0, 10.0), (0.0, 0.0, 0.0, 10.0)) == math.inf


def test_overlap_pairs_take_the_best_one_to_one_overlaps_down_to_the_minimum_itself():
    boxes = [(0.0, 0.0, 10.0, 10.0), (100.0, 0.0, 110.0, 10.0)]
    detections = [det((100.0, 0.0, 110.0, 10.0)), det((0.0, 0.0, 10.0, 10.0)), det((5.0, 0.0, 15.0, 10.0))]
    assert sorted(overlap_pairs(boxes, detections, 0.3)) == [(0, 1), (1, 0)]
    # IoU 1/3 exactly: at the minimum it pairs, above it it does not.
    assert overlap_pairs([boxes[0]], [detections[2]], 1.0 / 3.0) == [(0, 0)]
    assert overlap_pairs([boxes[0]], [detections[2]], 0.34) == []


def test_near_pairs_take_the_nearest_one_to_one_within_the_limit_of_the_tracks_side():
    # Two tracks of 10 x 10 px animals; the detections lie 6 and 4 px off them, and one 12 px off the first.
    boxes = [(0.0, 0.0, 10.0, 10.0), (100.0, 0.0, 110.0, 10.0)]
    detections = [det((104.0, 0.0, 114.0, 10.0)), det((12.0, 0.0, 22.0, 10.0)), det((6.0, 0.0, 16.0, 10.0))]
    assert sorted(near_pairs(boxes, detections, 1.0)) == [(0, 2), (1, 0)]
    # 0.6 sides exactly: at the limit it pairs, below it it does not; 0 turns the stage off.
    assert near_pairs([boxes[0]], [detections[2]], 0.6) == [(0, 0)]
    assert near_pairs([boxes[0]], [detections[2]], 0.59) == []
    assert near_pairs(boxes, detections, 0.0) == []
    assert near_pairs([boxes[0]], [det(boxes[0])], 0.0) == [], "0 is off, not a limit met by the same box"
    # A detection of another size is another animal, however near.
    assert near_pairs([boxes[0]], [det((2.0, 0.0, 17.0, 10.0)), det((1.0, 0.0, 8.0, 7.0))], 1.0) == [(0, 0)]
    assert near_pairs([boxes[0]], [det((0.0, 0.0, 21.0, 10.0))], 10.0) == []
    assert near_pairs([], detections, 1.0) == [] and near_pairs(boxes, [], 1.0) == []


def test_inside_pairs_take_the_detections_lying_most_inside_each_box_one_to_one_above_the_minimum():
    boxes = [(0.0, 0.0, 20.0, 10.0), (100.0, 0.0, 120.0, 10.0)]
    # An upright box half inside the first, one wholly inside the second, and one three quarters inside the first.
    detections = [det((15.0, 0.0, 25.0, 10.0)), det((105.0, 0.0, 110.0, 10.0)), det((12.5, 0.0, 22.5, 10.0))]
    assert sorted(inside_pairs(boxes, detections, 0.5)) == [(0, 2), (1, 1)]
    # Above the minimum only: half inside is not more than half.
    assert inside_pairs([boxes[0]], [detections[0]], 0.5) == []
    assert inside_pairs([boxes[0]], [detections[0]], 0.49) == [(0, 0)]
    assert inside_pairs([], detections, 0.5) == [] and inside_pairs(boxes, [], 0.5) == []
