import cv2
import numpy as np
import pytest

from perception.configuration import ConfigError
from perception.detection import FrameContext
from perception.types import Window, WindowKind
from sim.gt_detector import SceneTruth, SimGtConfig, SimGtDetector, is_sim_gt, load_sim_gt, parse_spec

NOISELESS = SimGtConfig(miss_rate=0.0, false_positive_rate=0.0, box_jitter_px=0.0, score_std=0.0)


def make_scene(root, frames=3, size=(400, 300)):
    """Animal 1 (zebra) a 40x20 block moving right 10 px a frame; animal 2 (giraffe) fixed at 300,200."""
    (root / "masks").mkdir(parents=True)
    (root / "gt").mkdir()
    rows = []
    for index in range(1, frames + 1):
        ids = np.zeros(size[::-1], np.uint16)
        x = 50 + 10 * (index - 1)
        ids[100:120, x : x + 40] = 1
        ids[200:230, 300:330] = 2
        cv2.imwrite(str(root / "masks" / f"{index:06d}.png"), ids)
        rows += [f"{index},1,{x},100,40,20,1,22,1.0", f"{index},2,300,200,30,30,1,23,1.0"]
    (root / "gt" / "gt.txt").write_text("\n".join(rows) + "\n")
    return root


def frame(size=(400, 300)):
    return np.zeros((size[1], size[0], 3), np.uint8)


def on(index: int) -> FrameContext:
    return FrameContext(index, index / 30.0)


def test_full_frame_query_returns_exact_boxes_masks_and_classes(tmp_path):
    det = SimGtDetector(SceneTruth(make_scene(tmp_path)), NOISELESS)
    found = sorted(det.detect_sliced(frame(), on(2)), key=lambda d: d.box)
    assert [d.box for d in found] == [(60.0, 100.0, 100.0, 120.0), (300.0, 200.0, 330.0, 230.0)]
    assert [d.class_name for d in found] == ["zebra", "giraffe"]
    assert [d.class_id for d in found] == [22, 23]
    assert found[0].mask.shape == (20, 40) and found[0].mask.all() and found[0].mask_offset == (60, 100)
    assert not any(d.at_window_edge for d in found)
    assert found[0].score == pytest.approx(NOISELESS.score_mean)


def test_window_query_clips_and_flags_animals_cut_by_the_window(tmp_path):
    det = SimGtDetector(SceneTruth(make_scene(tmp_path)), NOISELESS)
    inside, cut, empty = det.detect_windows(
        frame(), [Window(0, 0, 200, 200, WindowKind.BORDER), Window(70, 50, 100, 100, WindowKind.TRACK),
                  Window(150, 150, 100, 50, WindowKind.INTERIOR)], on(1)
    )  # fmt: skip
    assert [(d.box, d.at_window_edge) for d in inside] == [((50.0, 100.0, 90.0, 120.0), False)]
    assert [(d.box, d.at_window_edge) for d in cut] == [((70.0, 100.0, 90.0, 120.0), True)]
    assert cut[0].mask.shape == (20, 20)
    assert empty == []


def test_noise_is_seeded_and_independent_of_query_order(tmp_path):
    scene = SceneTruth(make_scene(tmp_path, frames=3))
    noisy = SimGtConfig(miss_rate=0.3, false_positive_rate=0.5, box_jitter_px=3.0, seed=7)
    windows = [Window(0, 0, 400, 300, WindowKind.FULL), Window(0, 0, 200, 200, WindowKind.BORDER)]
    a, b = SimGtDetector(scene, noisy), SimGtDetector(scene, noisy)
    for index in (1, 2, 3):
        forward = a.detect_windows(frame(), windows, on(index))
        backward = b.detect_windows(frame(), windows[::-1], on(index))[::-1]
        assert [[d.box for d in ds] for ds in forward] == [[d.box for d in ds] for ds in backward]
    other = SimGtDetector(scene, noisy.model_copy(update={"seed": 8}))

    def boxes(det):
        return [d.box for i in (1, 2, 3) for d in det.detect_sliced(frame(), on(i))]

    assert boxes(SimGtDetector(scene, noisy)) != boxes(other)


def test_miss_rate_false_positives_and_jitter_match_their_settings(tmp_path):
    scene = SceneTruth(make_scene(tmp_path, frames=200))
    det = SimGtDetector(scene, SimGtConfig(miss_rate=0.25, false_positive_rate=0.5, box_jitter_px=2.0, seed=1))
    true_hits, false_hits, errors = 0, 0, []
    for index in range(1, 201):
        x = 50 + 10 * (index - 1)
        if x >= 400:
            break
        truth = [(x, 100, min(x + 40, 400), 120), (300, 200, 330, 230)]
        for d in det.detect_sliced(frame(), on(index)):
            dists = [np.abs(np.subtract(d.box, t)).max() for t in truth]
            if min(dists) < 10:
                true_hits += 1
                errors.extend(np.subtract(d.box, truth[int(np.argmin(dists))]))
            else:
                false_hits += 1
    frames = index - 1
    assert true_hits / (2 * frames) == pytest.approx(0.75, abs=0.1)
    assert false_hits / (2 * frames) == pytest.approx(0.5, abs=0.2)
    assert np.std(errors) == pytest.approx(2.0, abs=0.6)


def test_mask_erosion_shrinks_masks(tmp_path):
    det = SimGtDetector(SceneTruth(make_scene(tmp_path)), NOISELESS.model_copy(update={"mask_erosion_px": 2}))
    zebra = min(det.detect_sliced(frame(), on(1)), key=lambda d: d.box)
    assert zebra.mask.shape == (16, 36) and zebra.box == (52.0, 102.0, 88.0, 118.0)


def test_spec_parsing_and_errors(tmp_path):
    scene = make_scene(tmp_path / "scene")
    assert is_sim_gt(f"sim-gt:{scene}") and not is_sim_gt("model.onnx")
    path, config = parse_spec(f"sim-gt:{scene}?miss_rate=0.2&box_jitter_px=1.5")
    assert (
        path == scene and config.miss_rate == 0.2 and config.box_jitter_px == 1.5 and config.false_positive_rate == 0.02
    )
    with pytest.raises(ConfigError, match="miss_rat: unknown key"):
        parse_spec(f"sim-gt:{scene}?miss_rat=0.2")
    with pytest.raises(ConfigError, match=r"absent: no ground truth \(gt/gt.txt\)"):
        load_sim_gt(f"sim-gt:{tmp_path / 'absent'}")
    det = load_sim_gt(f"sim-gt:{scene}")
    with pytest.raises(ConfigError, match="400x300 but the frame is 200x100"):
        det.detect_sliced(frame((200, 100)), on(1))


def test_the_frame_is_the_calls_context_not_the_previous_call(tmp_path):
    """Two detectors asked about the same frames in different orders answer alike: nothing carries over."""
    scene = SceneTruth(make_scene(tmp_path, frames=3))
    noisy = SimGtConfig(miss_rate=0.3, false_positive_rate=0.5, box_jitter_px=3.0, seed=7)
    a, b = SimGtDetector(scene, noisy), SimGtDetector(scene, noisy)
    ahead = {i: [d.box for d in a.detect_sliced(frame(), on(i))] for i in (1, 2, 3)}
    behind = {i: [d.box for d in b.detect_sliced(frame(), on(i))] for i in (3, 1, 2)}
    assert ahead == behind
    assert ahead[1] != ahead[3], "the zebra moves 20 px between frames 1 and 3"


def test_a_truth_source_of_ones_own_feeds_the_same_noise_model(tmp_path):
    """The noise model asks its truth source only for a frame's id map and an animal's class."""
    scene = SceneTruth(make_scene(tmp_path, frames=2))

    class InMemory:
        name = "memory"
        has_masks = True

        def id_map(self, index, shape):
            return scene.id_map(index, shape)

        def class_id(self, index, animal_id):
            return 20

    det = SimGtDetector(InMemory(), NOISELESS)
    assert det.model == "sim-gt:memory"
    found = sorted(det.detect_sliced(frame(), on(2)), key=lambda d: d.box)
    reference = sorted(SimGtDetector(scene, NOISELESS).detect_sliced(frame(), on(2)), key=lambda d: d.box)
    assert [d.box for d in found] == [d.box for d in reference] and len(found) == 2
    assert {d.class_name for d in found} == {"elephant"}


def boxes_only(root, rows: list[str]):
    (root / "gt").mkdir(parents=True)
    (root / "gt" / "gt.txt").write_text("\n".join(rows) + "\n")
    return root


def test_a_ground_truth_of_boxes_alone_answers_with_its_boxes_and_no_masks(tmp_path):
    # A human ground truth of real footage: boxes with fractional corners, no masks/ folder. Animal 3 stands in
    # front of animal 1 (its box inside 1's) and keeps its own box; animal 9 is marked ignore (conf 0).
    scene = boxes_only(tmp_path, ["2,1,50.4,100,40,20.5,1,22,1", "2,3,60,105,10,8,1,22,1", "2,9,300,200,30,30,0,22,1"])
    det = SimGtDetector(SceneTruth(scene), NOISELESS.model_copy(update={"min_visible_px": 1}))
    found = sorted(det.detect_sliced(frame(), on(2)), key=lambda d: d.box)
    assert [d.box for d in found] == [(50.0, 100.0, 91.0, 121.0), (60.0, 105.0, 70.0, 113.0)]
    assert all(d.mask is None for d in found)
    assert det.detect_sliced(frame(), on(1)) == []
    cut = det.detect_windows(frame(), [Window(0, 0, 80, 200, WindowKind.BORDER)], on(2))[0]
    assert sorted((d.box, d.at_window_edge) for d in cut) == [
        ((50.0, 100.0, 80.0, 121.0), True),
        ((60.0, 105.0, 70.0, 113.0), False),
    ]
