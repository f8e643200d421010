"""Slicing, merging, NMS and letterboxing on hand-made inputs."""

from __future__ import annotations

import numpy as np
import pytest

from perception.detector import DetectorConfig, merge_detections, sliced_windows
from perception.detector.images import check_frame
from perception.detector.errors import ImageError
from perception.detector.letterbox import letterbox
from perception.detector.nms import nms
from perception.types import Detection, Window, WindowKind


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


def test_nms_keeps_a_box_whose_iou_is_exactly_the_threshold():
    # Intersection 2, union 4: IoU 0.5 exactly. Only an IoU that exceeds the threshold suppresses.
    boxes = np.array([[0, 0, 3, 1], [1, 0, 4, 1], [0.5, 0, 3.5, 1]], dtype=float)
    scores = np.array([0.9, 0.8, 0.7])
    assert nms(boxes, scores, np.zeros(3, np.int64), 0.5).tolist() == [0, 1]


@pytest.mark.parametrize("offset", [(0.0, 0.0), (300.0, 100.0), (100.0, 300.0)])
def test_nms_suppresses_a_copy_of_a_box_anywhere_and_of_any_size(offset):
    # Boxes under a pixel across (down to 0.5 x 1 px, union below 1 px^2) and away from the origin on either
    # axis: a copy has IoU 1 with its original, whatever the scale or where it lies.
    ox, oy = offset
    for width, height in ((0.5, 1.0), (0.5, 40.0), (40.0, 0.5), (30.0, 20.0)):
        box = [ox, oy, ox + width, oy + height]
        boxes = np.array([box, box], dtype=float)
        assert nms(boxes, np.array([0.9, 0.8]), np.zeros(2, np.int64), 0.9).tolist() == [0], (offset, width)


def test_nms_never_lets_apart_boxes_suppress_each_other():
    # At threshold 0 any overlap suppresses, so what is kept is exactly the boxes that touch no higher one:
    # side by side, one above the other, and diagonally apart.
    boxes = np.array([[0, 0, 2, 2], [10, 0, 12, 2], [0, 10, 2, 12], [10, 10, 12, 12], [1, 1, 3, 3]], dtype=float)
    scores = np.array([0.9, 0.8, 0.7, 0.6, 0.5])
    assert nms(boxes, scores, np.zeros(5, np.int64), 0.0).tolist() == [0, 1, 2, 3]


def test_nms_orders_equal_scores_by_index_and_returns_indices():
    rng = np.random.default_rng(0)
    scores = rng.integers(0, 3, 200) / 10.0
    # 200 boxes, none touching another: every one is kept, ties in input order (a sort that is not stable
    # reorders them, and runs would differ with the order the windows came in).
    boxes = np.array([[20.0 * i, 0.0, 20.0 * i + 10.0, 10.0] for i in range(200)])
    keep = nms(boxes, scores, np.zeros(200, np.int64), 0.5)
    expected = sorted(range(200), key=lambda i: (-scores[i], i))
    assert keep.tolist() == expected
    empty = nms(np.zeros((0, 4)), np.zeros(0), np.zeros(0, np.int64), 0.5)
    assert empty.dtype.kind == "i" and boxes[empty].shape == (0, 4)


def _det(box, score, edge=False, mask_value=True):
    x1, y1, x2, y2 = box
    mask = np.full((y2 - y1, x2 - x1), mask_value, dtype=bool)
    return Detection(box, score, 22, "zebra", mask=mask, mask_offset=(x1, y1), at_window_edge=edge)


def _in_window(window, box, score):
    """The view of ``box`` a detector gives in ``window``: clipped to it, at_window_edge where a window side cut it."""
    wx1, wy1, wx2, wy2 = (int(v) for v in window.box)
    x1, y1, x2, y2 = max(box[0], wx1), max(box[1], wy1), min(box[2], wx2), min(box[3], wy2)
    if x2 <= x1 or y2 <= y1:
        return None
    return _det((x1, y1, x2, y2), score, edge=(x1, y1, x2, y2) != tuple(box))


def test_neighbours_in_a_slice_stay_apart_and_an_animal_cut_by_a_slice_edge_is_one_box():
    windows = sliced_windows(1280, 640, 640, 0.2)
    assert [w.x for w in windows] == [0, 512, 640]
    # Two zebras walking in tight file inside the first slice: their boxes overlap by 60 % of either box
    # (IoU 0.43), which SAHI's greedy merging on intersection over the smaller box fused into one.
    first, second = (100, 200, 300, 300), (150, 220, 350, 320)
    # One zebra straddling the first slice's right edge: cut there and in the third slice, whole in the
    # second; its neighbour in file is whole in the second and third slices.
    straddling, neighbour = (560, 300, 760, 400), (740, 310, 940, 410)
    animals = [(first, 0.9), (second, 0.8), (straddling, 0.7), (neighbour, 0.6)]
    per_window = [(w, [v for box, score in animals if (v := _in_window(w, box, score)) is not None]) for w in windows]
    assert sum(d.at_window_edge for _, found in per_window for d in found) == 2
    merged = merge_detections(per_window, iou_threshold=0.5, ios_threshold=0.5)
    assert sorted(d.box for d in merged) == sorted(tuple(map(float, box)) for box, _ in animals)
    assert not any(d.at_window_edge for d in merged)


def test_an_animal_every_slice_cuts_is_the_union_of_its_views_with_the_best_score():
    left, right = Window(0, 0, 640, 640, WindowKind.BORDER), Window(512, 0, 640, 640, WindowKind.BORDER)
    a, b = _det((500, 100, 640, 200), 0.7, edge=True), _det((512, 110, 700, 190), 0.9, edge=True)
    (merged,) = merge_detections([(left, [a]), (right, [b])])
    assert merged.box == (500, 100, 700, 200)
    assert merged.score == 0.9
    assert merged.mask_offset == (500, 100) and merged.mask.shape == (100, 200)
    assert merged.mask.sum() == 140 * 100 + 188 * 80 - 128 * 80
    assert merged.at_window_edge


def test_a_view_cut_by_a_slice_border_does_not_widen_a_complete_one():
    left, right = Window(0, 0, 640, 640, WindowKind.BORDER), Window(512, 0, 640, 640, WindowKind.BORDER)
    complete = _det((560, 100, 630, 200), 0.8)
    cut = _det((512, 125, 630, 200), 0.95, edge=True)
    (merged,) = merge_detections([(left, [complete]), (right, [cut])])
    assert merged.box == complete.box and merged.mask.shape == complete.mask.shape
    assert merged.score == 0.95 and not merged.at_window_edge


def test_views_in_one_slice_are_never_merged_and_whole_views_from_two_slices_are_suppressed_at_iou():
    left, right = Window(0, 0, 640, 640, WindowKind.BORDER), Window(512, 0, 640, 640, WindowKind.BORDER)
    # A cut view inside a whole one of the same slice is another animal the slice's NMS kept.
    inner = merge_detections([(left, [_det((520, 100, 640, 200), 0.9, edge=True), _det((500, 90, 600, 210), 0.8)])])
    assert len(inner) == 2
    twice = merge_detections([(left, [_det((530, 100, 620, 200), 0.6)]), (right, [_det((532, 102, 622, 200), 0.9)])])
    assert [d.box for d in twice] == [(532, 102, 622, 200)]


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
