"""The detector on real imagery from ../shared: ground photo, 4K drone frame, KABR drone crops."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import av
import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from autonomy.cli import main
from autonomy.config import load_config
from perception.detector import ImageError, ModelError, load_detector, read_image
from perception.motio import read_mot
from perception.types import Detection, Window, WindowKind
from tests.helpers import REPO, shared_file

GIRAFFE, ZEBRA = 23, 22
GIRAFFE_BOX = (165, 30, 452, 446)
GROUND_MODELS = ("yolov8n-seg-320-fp32", "yolov8n-640-fp32", "yolo11n-320-fp32", "yolox-nano-416")


def iou(a, b) -> float:
    w = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    h = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = w * h
    return inter / ((a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter)


def mask_iou(a: Detection, b: Detection, shift_b: tuple[int, int]) -> float:
    """IoU of two detections' masks in frame pixels, ``b`` moved by ``shift_b``."""
    pixels = []
    for d, (dx, dy) in ((a, (0, 0)), (b, shift_b)):
        rows, cols = np.nonzero(d.mask)
        pixels.append(set(zip((cols + d.mask_offset[0] + dx).tolist(), (rows + d.mask_offset[1] + dy).tolist())))
    return len(pixels[0] & pixels[1]) / len(pixels[0] | pixels[1])


def whole(image: np.ndarray) -> Window:
    return Window(0, 0, image.shape[1], image.shape[0], WindowKind.FULL)


@pytest.fixture(scope="module")
def seg_detector():
    return load_detector(shared_file("models/yolov8n-seg-320-fp32.onnx"), threads=2)


@pytest.fixture(scope="module")
def ground_image() -> np.ndarray:
    return read_image(shared_file("data/ground/giraffe.jpg"))


@pytest.fixture(scope="module")
def drone_frame() -> np.ndarray:
    return read_image(shared_file("data/wildlive-dji0117/frames/000001.jpg"))


@pytest.fixture(scope="module")
def sliced_fp32(seg_detector, drone_frame) -> list[Detection]:
    return seg_detector.detect_sliced(drone_frame)


@pytest.mark.parametrize("model", GROUND_MODELS)
def test_ground_photo_giraffe_and_zebra(model, ground_image):
    detector = load_detector(shared_file(f"models/{model}.onnx"))
    found = detector.detect_windows(ground_image, [whole(ground_image)])[0]
    giraffes = [d for d in found if d.class_id == GIRAFFE]
    assert giraffes, f"{model}: no giraffe among {found}"
    assert max(iou(d.box, GIRAFFE_BOX) for d in giraffes) >= 0.5
    assert all(d.class_name == "giraffe" for d in giraffes)
    assert any(d.class_id == ZEBRA for d in found), f"{model}: no zebra among {found}"


def test_families_are_recognised_from_the_models():
    families = {
        model: load_detector(shared_file(f"models/{model}.onnx")).family
        for model in ("yolov8n-seg-320-int8", "yolo11n-320-int8", "yolox-nano-416")
    }
    assert families == {
        "yolov8n-seg-320-int8": "ultralytics-segment",
        "yolo11n-320-int8": "ultralytics-detect",
        "yolox-nano-416": "yolox",
    }


def test_window_results_are_in_frame_coordinates(seg_detector, ground_image):
    """The giraffe photo pasted into a large dark frame is found where it was pasted."""
    reference = seg_detector.detect_windows(ground_image, [whole(ground_image)])[0]
    giraffe = max((d for d in reference if d.class_id == GIRAFFE), key=lambda d: d.score)
    assert 0.2 < giraffe.mask.sum() / giraffe.area < 0.8, "a giraffe fills part of its box, not all"
    frame = np.full((1500, 2500, 3), 40, dtype=np.uint8)
    ox, oy = 1300, 700
    frame[oy : oy + ground_image.shape[0], ox : ox + ground_image.shape[1]] = ground_image
    # One window the size of the photo, one larger than the model input that must be shrunk.
    windows = [Window(ox, oy, ground_image.shape[1], ground_image.shape[0]), Window(ox - 70, oy - 70, 640, 640)]
    shifted = (giraffe.box[0] + ox, giraffe.box[1] + oy, giraffe.box[2] + ox, giraffe.box[3] + oy)
    for window, found in zip(windows, seg_detector.detect_windows(frame, windows)):
        best = max((d for d in found if d.class_id == GIRAFFE), key=lambda d: iou(d.box, shifted))
        assert iou(best.box, shifted) >= 0.9, window
        assert mask_iou(best, giraffe, (ox, oy)) >= 0.85, window


def test_boxes_cut_by_an_inner_window_side_are_marked(seg_detector, ground_image):
    """A window side inside the frame marks the cut giraffe; the frame's own edge does not."""
    (cut,) = seg_detector.detect_windows(ground_image, [Window(0, 0, 300, ground_image.shape[0])])
    assert any(d.class_id == GIRAFFE and d.at_window_edge for d in cut)
    (full,) = seg_detector.detect_windows(ground_image, [whole(ground_image)])
    assert not any(d.at_window_edge for d in full)


def test_drone_frame_sliced_zebras_with_masks_inside_boxes(sliced_fp32):
    zebras = [d for d in sliced_fp32 if d.class_id == ZEBRA]
    assert len(zebras) >= 11
    for d in zebras:
        assert d.mask is not None and d.mask.any(), d
        rows, cols = np.nonzero(d.mask)
        xs, ys = cols + d.mask_offset[0] + 0.5, rows + d.mask_offset[1] + 0.5
        x1, y1, x2, y2 = d.box
        assert xs.min() >= x1 - 1 and xs.max() <= x2 + 1 and ys.min() >= y1 - 1 and ys.max() <= y2 + 1


def test_concurrent_runs_find_exactly_what_one_run_at_a_time_finds(drone_frame):
    model = shared_file("models/yolov8n-seg-320-fp32.onnx")
    one = load_detector(model, threads=1).detect_sliced(drone_frame)
    two = load_detector(model, threads=1, concurrent_runs=2).detect_sliced(drone_frame)
    assert len(one) == len(two) >= 11
    for a, b in zip(one, two):
        assert (a.box, a.score, a.class_id, a.mask_offset) == (b.box, b.score, b.class_id, b.mask_offset)
        np.testing.assert_array_equal(a.mask, b.mask)


def truth_zebras(frame: int) -> list[tuple[float, float, float, float]]:
    """The zebras' (x1, y1, x2, y2) boxes on one frame of the real clip, from the project's verified ground truth."""
    truth = read_mot(REPO / "tests/data/wildlive-dji0117/gt.txt")
    rows = truth[(truth[:, 0] == frame) & (truth[:, 7] == ZEBRA)]
    return [(x, y, x + w, y + h) for x, y, w, h in rows[:, 2:6]]


def share_on(box, animal) -> float:
    """The fraction of ``box`` that lies on ``animal``'s box."""
    w = max(0.0, min(box[2], animal[2]) - max(box[0], animal[0]))
    h = max(0.0, min(box[3], animal[3]) - max(box[1], animal[1]))
    return w * h / ((box[2] - box[0]) * (box[3] - box[1]))


def test_drone_frame_sliced_finds_each_zebra_once_against_the_ground_truth(sliced_fp32):
    animals = truth_zebras(1)
    zebras = [d.box for d in sliced_fp32 if d.class_id == ZEBRA]
    # Each box belongs to the animal most of it lies on: views of one zebra from several slices are one box.
    owners = Counter(int(np.argmax([share_on(box, a) for a in animals])) for box in zebras)
    assert max(owners.values()) == 1, f"boxes per animal (ground-truth index: count): {dict(owners)}"
    assert all(max(share_on(box, a) for a in animals) >= 0.5 for box in zebras), "a box lies on no zebra"
    # MOT's one-to-one match at IoU 0.5: of 13 zebras the pair 3-4, which the detector sees as one, may be missed.
    overlap = np.array([[iou(box, a) for a in animals] for box in zebras])
    rows, cols = linear_sum_assignment(-overlap)
    matched = int(np.sum(overlap[rows, cols] >= 0.5))
    assert len(animals) == 13 and matched >= 11
    assert matched / len(zebras) >= 0.85, f"precision {matched}/{len(zebras)}"


def test_int8_and_fp32_find_the_same_zebras(sliced_fp32, drone_frame):
    int8 = load_detector(shared_file("models/yolov8n-seg-320-int8.onnx"), threads=2)
    assert int8.family == "ultralytics-segment"
    quantised = [d.box for d in int8.detect_sliced(drone_frame) if d.class_id == ZEBRA]
    floating = [d.box for d in sliced_fp32 if d.class_id == ZEBRA]
    # Each zebra of the verified ground truth is found by both models or by neither, with the same box.
    found = 0
    for zebra in truth_zebras(1):
        best = [max(boxes, key=lambda b: iou(b, zebra)) for boxes in (floating, quantised)]
        hits = [iou(b, zebra) >= 0.5 for b in best]
        assert hits[0] == hits[1], (zebra, best)
        if all(hits):
            found += 1
            assert iou(*best) >= 0.9, (zebra, best)
    assert found >= 11


@pytest.mark.parametrize("name", ["G0068-Run", "G0078-Browse", "G0105-Browse"])
def test_kabr_giraffe_crops_top_animal_is_a_giraffe(seg_detector, name):
    with av.open(str(shared_file(f"data/kabr/miniscenes/{name}.gif"))) as container:
        frames = [f.to_ndarray(format="bgr24") for f in container.decode(video=0)]
    assert len(frames) > 10
    tops = []
    for frame in frames:
        found = seg_detector.detect_windows(frame, [whole(frame)])[0]
        if found:
            tops.append(max(found, key=lambda d: d.score).class_id)
    assert tops, f"{name}: nothing detected in any frame"
    assert sum(t == GIRAFFE for t in tops) / len(tops) >= 0.9


def test_black_frame_gives_nothing(seg_detector):
    black = np.zeros((1080, 1920, 3), dtype=np.uint8)
    assert seg_detector.detect_sliced(black) == []
    assert seg_detector.detect_windows(black, [Window(0, 0, 640, 640)]) == [[]]


def test_missing_model_names_path_and_layout(tmp_path):
    missing = tmp_path / "nowhere.onnx"
    with pytest.raises(ModelError) as err:
        load_detector(missing)
    assert str(missing) in str(err.value) and "1x(4+nc)xN" in str(err.value)


def test_non_onnx_file_names_path_and_layout(tmp_path):
    text = tmp_path / "model.onnx"
    text.write_text("this is not a protobuf\n")
    with pytest.raises(ModelError) as err:
        load_detector(text)
    assert str(text) in str(err.value) and "1xNx(5+nc)" in str(err.value)


def test_unreadable_image_names_the_file(tmp_path):
    broken = tmp_path / "broken.jpg"
    broken.write_bytes(b"\xff\xd8\xff\xe0 truncated")
    with pytest.raises(ImageError, match="broken.jpg"):
        read_image(broken)
    with pytest.raises(ImageError, match="absent.png"):
        read_image(tmp_path / "absent.png")


def test_cli_writes_json_and_annotated_png(tmp_path):
    image = shared_file("data/ground/giraffe.jpg")
    model = shared_file("models/yolov8n-seg-320-fp32.onnx")
    assert main(["detect", str(image), "--model", str(model), "--out", str(tmp_path)]) == 0
    report = json.loads((tmp_path / "giraffe" / "detections.json").read_text())
    assert report["family"] == "ultralytics-segment" and report["slice"] == 640
    giraffes = [d for d in report["detections"] if d["class_name"] == "giraffe"]
    assert giraffes and max(iou(d["box"], GIRAFFE_BOX) for d in giraffes) >= 0.5
    assert all(d["mask_area"] > 0 and len(d["mask_outline"]) >= 3 for d in report["detections"])
    annotated = read_image(tmp_path / "giraffe" / "annotated.png")
    assert annotated.shape == (500, 500, 3)


def test_cli_without_model_detects_with_detector_model(tmp_path):
    image = shared_file("data/ground/giraffe.jpg")
    model = REPO / load_config(None).detector.model
    if not model.is_file():
        pytest.skip(f"the default model {model} is absent")
    assert main(["detect", str(image), "--out", str(tmp_path)]) == 0
    report = json.loads((tmp_path / "giraffe" / "detections.json").read_text())
    assert Path(report["model"]).resolve() == model.resolve() and report["family"] == "yolox"
    assert any(d["class_name"] == "giraffe" for d in report["detections"])


def test_cli_reports_a_bad_model_in_one_line(tmp_path, capsys):
    image = shared_file("data/ground/giraffe.jpg")
    assert main(["detect", str(image), "--model", str(tmp_path / "none.onnx"), "--out", str(tmp_path)]) == 2
    error = capsys.readouterr().err.strip()
    assert error.count("\n") == 0 and "none.onnx" in error
