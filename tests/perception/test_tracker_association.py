import numpy as np

from perception.tracker.association import Candidate, association, box_iou, intersection_over_smaller, point_over_area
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
