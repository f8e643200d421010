import cv2
import numpy as np

from perception.tracker import TrackerConfig
from perception.tracker.flow import track_points
from perception.tracker.points import select_points, to_gray, with_estimated_mask
from perception.types import Detection
from tests.perception.tracker_scenes import Scene


def _blob_detection(mask: np.ndarray) -> Detection:
    rows, cols = np.nonzero(mask)
    x1, y1, x2, y2 = cols.min(), rows.min(), cols.max() + 1, rows.max() + 1
    return Detection(
        (float(x1), float(y1), float(x2), float(y2)), 0.9, 22, "zebra", mask[y1:y2, x1:x2].copy(), (int(x1), int(y1))
    )


def test_points_are_the_strongest_harris_corners_inside_the_eroded_mask():
    scene = Scene(400, 300, [(200, 150, 60, 40, 0, 0)], seed=5)
    frame, masks = scene.render(1)
    gray = to_gray(frame)
    config = TrackerConfig()
    points = select_points(gray, _blob_detection(masks[0]), 5, config)
    assert points.shape == (5, 2)
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (11, 11))
    eroded = cv2.erode(masks[0].astype(np.uint8), kernel).astype(bool)
    assert eroded[points[:, 1].astype(int), points[:, 0].astype(int)].all()
    response = cv2.cornerHarris(gray.astype(np.float32), 3, 3, 0.04)
    assert np.isclose(response[int(points[0, 1]), int(points[0, 0])], response[eroded].max(), rtol=1e-3)
    again = select_points(gray, _blob_detection(masks[0]), 5, config)
    assert np.array_equal(points, again), "ranking by response must be reproducible"


def test_flat_animal_falls_back_to_its_mask_centroid():
    gray = np.full((200, 200), 90, np.uint8)
    mask = np.zeros((200, 200), bool)
    cv2.circle(mask.view(np.uint8), (100, 80), 20, 1, -1)
    points = select_points(gray, _blob_detection(mask), 5, TrackerConfig())
    assert points.shape == (1, 2)
    assert np.allclose(points[0], (100, 80), atol=1)


def test_a_mask_thinner_than_the_erosion_still_gets_points_inside_it():
    scene = Scene(200, 200, [(100, 100, 30, 3, 0, 0)], seed=2)
    frame, masks = scene.render(1)
    points = select_points(to_gray(frame), _blob_detection(masks[0]), 5, TrackerConfig())
    assert 1 <= len(points) <= 5
    assert masks[0][points[:, 1].astype(int), points[:, 0].astype(int)].all()


def test_colour_conversion_uses_bgr_weights():
    frame = np.zeros((4, 4, 3), np.uint8)
    frame[..., 0] = 255  # pure blue in BGR
    assert to_gray(frame)[0, 0] == round(0.114 * 255)


def test_lk_on_crops_agrees_with_lk_on_the_whole_frame():
    scene = Scene(
        1920, 1080, [(300, 300, 40, 25, 6, 3), (1500, 800, 35, 30, -5, 4), (1000, 200, 30, 30, 2, -7)], seed=7
    )
    first, masks = scene.render(1)
    second, _ = scene.render(2)
    config = TrackerConfig()
    g1, g2 = to_gray(first), to_gray(second)
    sets = [select_points(g1, _blob_detection(m), 5, config) for m in masks]
    crops = track_points(g1, g2, sets, config)
    whole = track_points(g1, g2, sets, TrackerConfig(lk_use_crops=False))
    for blob, (pc, kc), (pw, kw) in zip(scene.blobs, crops, whole):
        both = kc & kw
        assert both.sum() >= 3
        assert np.abs(pc[both] - pw[both]).max() < 0.05
        assert np.allclose(pc[both] - sets[scene.blobs.index(blob)][both], (blob.vx, blob.vy), atol=0.5)


def test_forward_backward_check_rejects_points_on_an_unrelated_image():
    scene = Scene(400, 300, [(200, 150, 40, 30, 0, 0)], seed=1)
    frame, masks = scene.render(1)
    g1 = to_gray(frame)
    other = to_gray(Scene(400, 300, [], seed=99).render(1)[0])
    pts = select_points(g1, _blob_detection(masks[0]), 5, TrackerConfig())
    ((_, keep),) = track_points(g1, other, [pts], TrackerConfig(lk_fb_max_error_px=0.5))
    assert not keep.all()


def _diagonal_zebra(size: int = 160, seed: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Textured ground with a black-and-white animal 60 x 16 px lying at 45 degrees: its box is over half ground."""
    rng = np.random.default_rng(seed)
    ground = cv2.GaussianBlur(rng.normal(110, 18, (size, size)).astype(np.float32), (0, 0), 1.5)
    body = np.zeros((size, size), np.uint8)
    cv2.ellipse(body, (size // 2, size // 2), (30, 8), 45, 0, 360, 1, -1)
    coat = np.where(cv2.GaussianBlur(rng.normal(0, 1, (size, size)).astype(np.float32), (0, 0), 1.2) > 0, 230.0, 25.0)
    gray = np.where(body.astype(bool), coat, ground)
    return np.clip(gray, 0, 255).astype(np.uint8), body.astype(bool)


def _box_only(mask: np.ndarray) -> Detection:
    rows, cols = np.nonzero(mask)
    box = (float(cols.min()), float(rows.min()), float(cols.max() + 1), float(rows.max() + 1))
    return Detection(box, 0.9, 22, "zebra")


def test_a_box_without_a_mask_gets_one_of_the_pixels_unlike_the_ground_around_it():
    gray, body = _diagonal_zebra()
    detection = _box_only(body)
    estimated = with_estimated_mask(gray, detection)
    x, y = estimated.mask_offset
    mask = np.zeros_like(body)
    mask[y : y + estimated.mask.shape[0], x : x + estimated.mask.shape[1]] = estimated.mask
    overlap = (mask & body).sum() / (mask | body).sum()
    box_share = body.sum() / ((detection.box[2] - detection.box[0]) * (detection.box[3] - detection.box[1]))
    assert box_share < 0.45 and overlap >= 0.75, (box_share, overlap)
    points = select_points(gray, estimated, 5, TrackerConfig())
    assert len(points) == 5 and body[points[:, 1].astype(int), points[:, 0].astype(int)].all()


def test_a_box_no_different_from_its_surroundings_is_kept_whole_and_a_mask_is_kept_as_it_is():
    flat = np.full((100, 100), 120, np.uint8)
    detection = Detection((30.0, 40.0, 60.0, 50.0), 0.9, 22, "zebra")
    estimated = with_estimated_mask(flat, detection)
    assert estimated.mask.shape == (10, 30) and estimated.mask.all() and estimated.mask_offset == (30, 40)
    gray, body = _diagonal_zebra()
    masked = _blob_detection(body)
    assert with_estimated_mask(gray, masked) is masked
    # A mask that fills its box (a ground truth's rectangle) says no more than the box.
    x1, y1, x2, y2 = (int(v) for v in _box_only(body).box)
    rectangle = Detection(_box_only(body).box, 0.9, 22, "zebra", np.ones((y2 - y1, x2 - x1), bool), (x1, y1))
    assert np.array_equal(with_estimated_mask(gray, rectangle).mask, with_estimated_mask(gray, _box_only(body)).mask)
