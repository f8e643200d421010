"""The native-scale second look at sliced detections, worked by hand."""

from __future__ import annotations

import numpy as np
import pytest

from perception.detector.refine import refine_detections, refined, refinement_windows
from perception.types import Detection, Window, WindowKind

ZEBRA, GIRAFFE = 22, 23


def zebra(box, score=0.8, cut=False, class_id=ZEBRA, mask=None):
    return Detection(
        box, score, class_id, "zebra", mask=mask, mask_offset=(int(box[0]), int(box[1])), at_window_edge=cut
    )


def test_each_window_is_the_model_input_centred_on_its_detection():
    (window,) = refinement_windows([zebra((1172, 949, 1412, 1115))], (416, 416), (3840, 2160))
    # Centre (1292, 1032) less half the input on each axis.
    assert window == Window(1084, 824, 416, 416, WindowKind.TRACK)


def test_windows_at_the_frame_edge_are_pulled_inside_it():
    windows = refinement_windows([zebra((0, 10, 100, 60)), zebra((3800, 2100, 3840, 2160))], (416, 320), (3840, 2160))
    assert windows == [Window(0, 0, 416, 320, WindowKind.TRACK), Window(3424, 1840, 416, 320, WindowKind.TRACK)]


def test_a_detection_the_input_could_not_hold_whole_gets_no_window():
    # 0.9 of 416 is 374.4 px: a box that wide would touch the window's sides once the centring is a few px off.
    assert refinement_windows(
        [zebra((0, 0, 375, 100)), zebra((0, 0, 374, 100)), zebra((0, 0, 100, 375))], (416, 416), (3840, 2160)
    ) == [None, Window(0, 0, 416, 416, WindowKind.TRACK), None]


def test_the_tightest_matching_view_replaces_a_box_that_took_in_the_shadow():
    slice_view = zebra((1172, 949, 1412, 1115), score=0.7, cut=True)
    mask = np.ones((115, 204), bool)
    views = [
        zebra((1128, 948, 1442, 1128), score=0.6),  # larger than the sliced box: never taken
        zebra((1209, 954, 1413, 1069), score=0.5, mask=mask),
        zebra((1360, 1010, 1500, 1126), score=0.9),  # the neighbour: low IoU
    ]
    better = refined(slice_view, views, min_iou=0.3)
    assert better.box == (1209, 954, 1413, 1069)
    assert better.mask is mask and better.mask_offset == (1209, 954)
    # The better score of the two views, the class, and no cut: the native view saw the animal whole.
    assert better.score == 0.7 and better.class_id == ZEBRA and not better.at_window_edge
    surer = refined(zebra((1172, 949, 1412, 1115), score=0.4), views[1:], min_iou=0.3)
    assert surer.score == 0.5


@pytest.mark.parametrize(
    "view",
    [
        zebra((1209, 954, 1413, 1069), cut=True),
        zebra((1209, 954, 1413, 1069), class_id=GIRAFFE),
        zebra((1100, 940, 1420, 1120)),  # larger
        zebra((1300, 1000, 1360, 1040)),  # IoU 0.06
    ],
    ids=["cut", "other-class", "larger", "too-little-overlap"],
)
def test_a_view_that_does_not_tighten_the_box_leaves_it(view):
    assert refined(zebra((1172, 949, 1412, 1115)), [view], min_iou=0.3) is None


def test_min_iou_is_inclusive():
    # IoU of (0, 0, 100, 100) and (0, 0, 100, 50) is exactly 0.5.
    assert refined(zebra((0, 0, 100, 100)), [zebra((0, 0, 100, 50))], min_iou=0.5).box == (0, 0, 100, 50)
    assert refined(zebra((0, 0, 100, 100)), [zebra((0, 0, 100, 50))], min_iou=0.51) is None


def test_two_detections_refined_onto_one_animal_keep_the_higher_score():
    a, b = zebra((100, 100, 300, 220), score=0.6), zebra((150, 100, 330, 200), score=0.9)
    views = [[zebra((150, 100, 320, 200))], [zebra((150, 100, 320, 200))]]
    (kept,) = refine_detections([a, b], views, min_iou=0.3, nms_iou=0.5)
    assert kept.score == 0.9 and kept.box == (150, 100, 320, 200)


def test_neighbours_the_slice_merge_kept_apart_stay_apart_when_neither_is_refined():
    # IoU 0.6: NMS would drop one, but neither box changed, so the merge's decision stands.
    a, b = zebra((0, 0, 100, 100), score=0.9), zebra((0, 0, 100, 60), score=0.5)
    assert refine_detections([a, b], [None, []], min_iou=0.3, nms_iou=0.5) == [a, b]


def test_a_refined_box_that_lands_on_an_unrefined_neighbour_goes_if_its_score_is_lower():
    kept = zebra((0, 0, 100, 60), score=0.9)
    moved = zebra((0, 0, 120, 100), score=0.5)
    result = refine_detections([kept, moved], [None, [zebra((0, 0, 100, 62))]], min_iou=0.3, nms_iou=0.5)
    assert result == [kept]


def test_detections_keep_their_order():
    a, b, c = zebra((0, 0, 50, 50), 0.3), zebra((500, 0, 550, 50), 0.9), zebra((1000, 0, 1050, 50), 0.6)
    assert refine_detections([a, b, c], [None, None, None], min_iou=0.3, nms_iou=0.5) == [a, b, c]
