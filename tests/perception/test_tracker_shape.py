"""Rotation-aware boxes: a turning animal's box changes shape with its points, a still one does not."""

import math

import cv2
import numpy as np
import pytest

from perception.tracker.shape import moved_box, oriented_shape, rotation
from perception.types import Detection


def rotated_rectangle(length: float, width: float, degrees: float, centre=(200.0, 150.0), size=(400, 300)):
    """A detection whose mask is a filled rectangle turned by ``degrees``, its box the mask's bounds."""
    corners = cv2.boxPoints((centre, (length, width), degrees))
    mask = np.zeros(size[::-1], np.uint8)
    cv2.fillPoly(mask, [np.round(corners).astype(np.int32)], 1)
    rows, cols = np.nonzero(mask)
    box = (float(cols.min()), float(rows.min()), float(cols.max() + 1), float(rows.max() + 1))
    return Detection(box=box, score=0.9, class_id=22, class_name="zebra", mask=mask.astype(bool))


def turn(points: np.ndarray, degrees: float, about: np.ndarray) -> np.ndarray:
    a = math.radians(degrees)
    r = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    return (points - about) @ r.T + about


def width_height(box):
    return box[2] - box[0], box[3] - box[1]


@pytest.mark.parametrize("start, by", [(0.0, 90.0), (20.0, 30.0), (10.0, -40.0)])
def test_a_turning_animal_gets_the_box_of_its_turned_mask(start, by):
    det = rotated_rectangle(130, 35, start)
    shape = oriented_shape(det, min_spread_px=8.0)
    centre = np.array([200.0, 150.0])
    anchors = np.array([[150, 145], [180, 155], [210, 148], [240, 152], [255, 150]], np.float32)
    points = turn(anchors, by, centre) + np.array([12.0, -7.0])
    box = moved_box(np.asarray(det.box), shape, anchors, points)
    truth = rotated_rectangle(130, 35, start + by, centre=(212.0, 143.0)).box
    np.testing.assert_allclose(width_height(box), width_height(truth), atol=3.0)
    np.testing.assert_allclose(box, truth, atol=3.0)


def test_a_still_animal_keeps_its_box_and_a_moving_one_is_shifted():
    det = rotated_rectangle(130, 35, 15.0)
    shape = oriented_shape(det, min_spread_px=8.0)
    anchors = np.array([[150, 145], [180, 155], [210, 148], [240, 152]], np.float32)
    assert moved_box(np.asarray(det.box), shape, anchors, anchors.copy()) == pytest.approx(det.box)
    shifted = moved_box(np.asarray(det.box), shape, anchors, anchors + np.array([5.0, -3.0], np.float32))
    assert shifted == pytest.approx((det.box[0] + 5, det.box[1] - 3, det.box[2] + 5, det.box[3] - 3), abs=1e-4)


def test_points_too_close_or_too_few_give_no_rotation():
    centre = np.array([100.0, 100.0])
    close = np.array([[99, 100], [101, 100], [100, 102]], np.float64)
    assert rotation(close, turn(close, 45.0, centre), min_spread_px=8.0) == 0.0
    two = np.array([[50, 100], [150, 100]], np.float64)
    assert rotation(two, turn(two, 45.0, centre), min_spread_px=8.0) == 0.0
    spread = np.array([[50, 100], [150, 100], [100, 60]], np.float64)
    assert rotation(spread, turn(spread, 45.0, centre), min_spread_px=8.0) == pytest.approx(math.radians(45.0))


def test_a_detection_without_a_mask_has_no_shape_and_its_box_only_moves():
    det = Detection(box=(10.0, 20.0, 140.0, 55.0), score=0.9, class_id=22, class_name="zebra")
    assert oriented_shape(det, 8.0) is None
    anchors = np.array([[30, 30], [100, 40], [60, 50]], np.float32)
    box = moved_box(np.asarray(det.box), None, anchors, turn(anchors, 60.0, np.array([70.0, 40.0])))
    assert width_height(box) == pytest.approx(width_height(det.box))
