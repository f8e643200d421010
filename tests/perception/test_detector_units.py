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


def test_slicing_defaults_to_640_px_slices_overlapping_by_a_fifth():
    assert sliced_windows(3840, 2160) == sliced_windows(3840, 2160, 640, 0.2)
    assert {(w.width, w.height) for w in sliced_windows(1920, 1080)} == {(640, 640)}


def test_a_frame_smaller_than_a_slice_is_one_window():
    (only,) = sliced_windows(500, 300, 640, 0.2)
    assert (only.x, only.y, only.width, only.height) == (0, 0, 500, 300)


@pytest.mark.parametrize(
    "width, height, size, overlap",
    [(0, 100, 640, 0.2), (100, 0, 640, 0.2), (-1, 100, 640, 0.2), (100, 100, 0, 0.2), (100, 100, 640, 1.0),
     (100, 100, 640, -0.1), (100, 100, 640, 1.5)],
)  # fmt: skip
def test_slicing_refuses_what_has_no_slices_and_names_the_values(width, height, size, overlap):
    message = "frame size must be positive" if width <= 0 or height <= 0 else "need slice_size > 0"
    with pytest.raises(ValueError, match=f"{message}.*got"):
        sliced_windows(width, height, size, overlap)


def test_the_smallest_frames_slices_and_overlaps_are_accepted():
    assert [(w.x, w.y, w.width, w.height) for w in sliced_windows(1, 1, 640, 0.2)] == [(0, 0, 1, 1)]
    # No overlap is allowed: slices tile the frame edge to edge.
    assert [w.x for w in sliced_windows(1280, 100, 640, 0.0)] == [0, 640]
    # A 1 px slice, and a 2 px one overlapping by half, step a pixel at a time.
    assert [w.x for w in sliced_windows(3, 1, 1, 0.2)] == [0, 1, 2]
    assert [w.x for w in sliced_windows(4, 2, 2, 0.5)] == [0, 1, 2]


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


LEFT, RIGHT = Window(0, 0, 640, 640, WindowKind.BORDER), Window(512, 0, 640, 640, WindowKind.BORDER)


def test_a_cut_view_joins_a_whole_one_whose_part_in_the_shared_strip_it_half_covers_and_not_less():
    # The slices share x 512-640. The cut view's part there is x 512-640, y 100-200; the whole view's,
    # 110 px wide and 100 high, is the smaller part. Its top at y 150 puts half of it under the cut view's
    # (merged), at y 151 49 % (kept apart).
    cut = _det((490, 100, 640, 200), 0.9, edge=True)
    for top, merged_count in ((150, 1), (151, 2)):
        whole = _det((530, top, 700, top + 100), 0.6)
        merged = merge_detections([(LEFT, [cut]), (RIGHT, [whole])], ios_threshold=0.5)
        assert len(merged) == merged_count, top
    # Measured inside the strip, not over the whole boxes (where this long cut view would hold 32 % of the
    # whole view): the part left of the strip is not seen by the other slice.
    long_cut = _det((372, 100, 640, 200), 0.9, edge=True)
    whole = _det((530, 150, 700, 250), 0.6)
    assert len(merge_detections([(LEFT, [long_cut]), (RIGHT, [whole])], ios_threshold=0.5)) == 1


def test_the_overlap_is_over_the_smaller_part_wherever_the_parts_lie_along_the_strip():
    top, bottom = Window(0, 0, 640, 640, WindowKind.BORDER), Window(0, 512, 640, 640, WindowKind.BORDER)
    # The slices share y 512-640. The cut view's part (x 300-400, y 560-640) is the smaller; a whole view
    # below covering y 600-640 of it covers half of it (merged), one from y 601 49 % (kept apart).
    cut = _det((300, 560, 400, 640), 0.9, edge=True)
    for top_y, merged_count in ((600, 1), (601, 2)):
        whole = _det((0, top_y, 640, top_y + 100), 0.6)
        assert len(merge_detections([(top, [cut]), (bottom, [whole])], ios_threshold=0.5)) == merged_count
    # A small cut view wholly inside a large whole view's part: all of the smaller part is covered.
    small = _det((600, 100, 640, 200), 0.9, edge=True)
    large = _det((560, 100, 700, 300), 0.6)
    assert len(merge_detections([(LEFT, [small]), (RIGHT, [large])], ios_threshold=0.5)) == 1


def test_a_cut_view_over_a_neighbour_in_the_other_slice_stays_apart():
    neighbour = _det((600, 100, 760, 200), 0.8)
    # The neighbour's part in the strip (x 600-640, y 100-200) lies wholly inside this cut view's: the same animal.
    same = _det((560, 50, 640, 200), 0.9, edge=True)
    assert len(merge_detections([(LEFT, [same]), (RIGHT, [neighbour])], ios_threshold=0.5)) == 1
    # This one covers 40 % of it (y 160-200): another animal beside it.
    beside = _det((560, 160, 640, 300), 0.9, edge=True)
    apart = merge_detections([(LEFT, [beside]), (RIGHT, [neighbour])], ios_threshold=0.5)
    assert sorted(d.box for d in apart) == [(560, 160, 640, 300), (600, 100, 760, 200)]


def test_of_two_cut_views_in_one_slice_the_stronger_joins_the_whole_view():
    whole = _det((540, 100, 700, 200), 0.5)
    strong, weak = _det((520, 100, 640, 200), 0.9, edge=True), _det((530, 105, 640, 195), 0.4, edge=True)
    for order in ((strong, weak), (weak, strong)):
        merged = merge_detections([(LEFT, list(order)), (RIGHT, [whole])], ios_threshold=0.5)
        assert sorted((d.box, d.score) for d in merged) == [((530, 105, 640, 195), 0.4), ((540, 100, 700, 200), 0.9)]


def test_a_view_that_only_touches_the_shared_strip_is_kept_apart():
    top, bottom = Window(0, 0, 640, 640, WindowKind.BORDER), Window(0, 512, 640, 640, WindowKind.BORDER)
    # Ends exactly where the strip (y 512-640) begins: nothing of it lies in the strip.
    above = _det((100, 400, 200, 512), 0.9, edge=True)
    below = _det((100, 512, 200, 700), 0.8)
    merged = merge_detections([(top, [above]), (bottom, [below])], ios_threshold=0.5)
    assert sorted(d.box for d in merged) == [(100, 400, 200, 512), (100, 512, 200, 700)]


def test_views_without_masks_merge_into_a_maskless_detection_named_as_the_best_view():
    cut = Detection((500, 100, 640, 200), 0.9, 22, "zebra", at_window_edge=True)
    whole = Detection((520, 100, 700, 200), 0.6, 23, "giraffe")
    other = Detection((500, 100, 640, 200), 0.95, 22, "zebra", at_window_edge=True)
    (merged,) = merge_detections([(LEFT, [cut]), (RIGHT, [Detection(whole.box, 0.6, 22, "zebra")])])
    assert merged.mask is None and merged.mask_offset == (0, 0) and merged.box == whole.box
    assert (merged.class_id, merged.class_name, merged.score) == (22, "zebra", 0.9)
    # A giraffe's whole view is not a zebra's: a cut view merges only with its own class.
    assert len(merge_detections([(LEFT, [other]), (RIGHT, [whole])])) == 2
