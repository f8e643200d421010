"""Slicing, merging, NMS and letterboxing on hand-made inputs."""

from __future__ import annotations

import numpy as np
import pytest

from perception.detector import DetectorConfig, merge_detections, sliced_windows
from perception.detector.images import check_frame
from perception.detector.errors import ImageError
from perception.detector.letterbox import letterbox
from perception.detector.nms import greedy_nmm, nms
from perception.types import Detection, WindowKind


@pytest.mark.parametrize("width, height, columns, rows", [(3840, 2160, 8, 4), (1920, 1080, 4, 2)])
def test_slices_cover_the_frame_with_the_overlap_asked(width, height, columns, rows):
    windows = sliced_windows(width, height, 640, 0.2)
    assert len(windows) == columns * rows
    covered = np.zeros((height, width), dtype=bool)
    for w in windows:
        assert (w.width, w.height) == (640, 640)
        assert w.x + w.width <= width and w.y + w.height <= height
        covered[w.y : w.y + w.height, w.x : w.x + w.width] = True
    assert covered.all()
    xs = sorted({w.x for w in windows})
    assert all(a + 640 - b >= 128 for a, b in zip(xs, xs[1:])), "neighbours overlap by at least 20%"
    ys = sorted({w.y for w in windows})
    for w in windows:
        on_edge = w.x in (xs[0], xs[-1]) or w.y in (ys[0], ys[-1])
        assert w.kind is (WindowKind.BORDER if on_edge else WindowKind.INTERIOR)


def test_a_frame_smaller_than_a_slice_is_one_window():
    (only,) = sliced_windows(500, 300, 640, 0.2)
    assert (only.x, only.y, only.width, only.height) == (0, 0, 500, 300)


def test_nms_is_class_aware():
    boxes = np.array([[0, 0, 10, 10], [1, 1, 10, 10], [0, 0, 10, 10]], dtype=float)
    scores = np.array([0.9, 0.8, 0.7])
    assert nms(boxes, scores, np.array([1, 1, 2]), 0.5).tolist() == [0, 2]


def test_greedy_nmm_merges_on_intersection_over_the_smaller_box():
    # The small box lies inside the big one: IoU 0.04, IOS 1.
    boxes = np.array([[0, 0, 100, 100], [10, 10, 30, 30], [10, 10, 30, 30], [200, 0, 300, 100]], dtype=float)
    groups = greedy_nmm(boxes, np.array([0.9, 0.5, 0.6, 0.8]), np.array([0, 0, 1, 0]), 0.5)
    assert groups == [(0, [1]), (3, []), (2, [])]


def _det(box, score, edge=False, mask_value=True):
    x1, y1, x2, y2 = box
    mask = np.full((y2 - y1, x2 - x1), mask_value, dtype=bool)
    return Detection(box, score, 22, "zebra", mask=mask, mask_offset=(x1, y1), at_window_edge=edge)


def test_merging_unions_boxes_and_masks_and_keeps_the_best_score():
    a, b = _det((0, 0, 60, 40), 0.7), _det((20, 10, 100, 50), 0.9)
    (merged,) = merge_detections([a, b], 0.5)
    assert merged.box == (0, 0, 100, 50)
    assert merged.score == 0.9
    assert merged.mask_offset == (0, 0) and merged.mask.shape == (50, 100)
    assert merged.mask.sum() == 60 * 40 + 80 * 40 - 40 * 30
    assert not merged.at_window_edge


def test_a_view_cut_by_a_slice_border_does_not_widen_a_complete_one():
    complete = _det((0, 100, 70, 200), 0.8)
    cut = _det((0, 125, 170, 200), 0.3, edge=True)
    (merged,) = merge_detections([complete, cut], 0.5)
    assert merged.box == complete.box and merged.mask.shape == complete.mask.shape
    assert not merged.at_window_edge
    (both_cut,) = merge_detections([_det((0, 100, 70, 200), 0.8, edge=True), cut], 0.5)
    assert both_cut.box == (0, 100, 170, 200) and both_cut.at_window_edge


def test_letterbox_centres_or_pads_bottom_right_and_maps_back():
    image = np.full((200, 400, 3), 7, dtype=np.uint8)
    centred, placement = letterbox(image, 320, 320, centre=True)
    assert placement.scale == pytest.approx(0.8) and (placement.pad_x, placement.pad_y) == (0, 80)
    assert centred[0, 0, 0] == 114 and centred[160, 160, 0] == 7
    corner, placement = letterbox(image, 320, 320, centre=False)
    assert (placement.pad_x, placement.pad_y) == (0, 0) and corner[319, 0, 0] == 114
    back = placement.to_crop(np.array([[0.0, 0.0, 320.0, 160.0]]))
    assert back.tolist() == [[0.0, 0.0, 400.0, 200.0]]


def test_small_crops_are_padded_not_enlarged():
    padded, placement = letterbox(np.zeros((100, 50, 3), dtype=np.uint8), 320, 320, centre=True)
    assert placement.scale == 1.0 and padded.shape == (320, 320, 3)


@pytest.mark.parametrize("frame", [np.zeros((10, 10), np.uint8), np.zeros((10, 10, 3), np.float32), "frame.jpg"])
def test_frames_that_are_not_bgr_uint8_are_refused(frame):
    with pytest.raises(ImageError, match="HxWx3 uint8"):
        check_frame(frame)


def test_config_defaults_keep_elephant_zebra_giraffe():
    config = DetectorConfig()
    assert config.class_filter == (20, 22, 23)
    assert (config.slice_size, config.slice_overlap, config.merge_ios) == (640, 0.2, 0.5)
    assert config.providers[0] == "TensorrtExecutionProvider" and config.providers[-1] == "CPUExecutionProvider"
