"""The tracker benchmark: its timed pipeline, its tables and plot, and scripts/bench_trackers.py end to end."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import cv2
import numpy as np
import pytest

from perception.benchmark import (
    BenchRow,
    TrackerSpec,
    draw_fps_idf1_plot,
    markdown_table,
    parse_tracker_spec,
    run_pipeline,
)
from perception.detection import FrameContext
from perception.frames import FolderSource
from perception.types import Detection, Window
from tests.helpers import REPO, mot_iou, shared_file

SCRIPT = REPO / "scripts" / "bench_trackers.py"
WIDTH, HEIGHT, SIDE, STEP = 1280, 720, 80, 4
FRAMES = 8
LABELS = ["wildlive-1w", "wildlive-2w", "wildlive-4w", "wildlive-8w", "wildlive-16w", "wildlive-24w",
          "sort", "bytetrack", "ocsort"]  # fmt: skip


def _square_box(index: int) -> tuple[float, float, float, float]:
    x = 300 + STEP * (index - 1)
    return (float(x), 300.0, float(x + SIDE), 300.0 + SIDE)


@pytest.fixture(scope="module")
def moving_square(tmp_path_factory):
    """A folder of frames: a textured square moving right by STEP px per frame on a noisy ground."""
    folder = tmp_path_factory.mktemp("square")
    rng = np.random.default_rng(5)
    ground = rng.integers(60, 90, (HEIGHT, WIDTH, 3), dtype=np.uint8)
    texture = rng.integers(0, 255, (SIDE, SIDE, 3), dtype=np.uint8)
    for index in range(1, FRAMES + 1):
        frame = ground.copy()
        x1, y1, _, _ = (int(v) for v in _square_box(index))
        frame[y1 : y1 + SIDE, x1 : x1 + SIDE] = texture
        cv2.imwrite(str(folder / f"{index:06d}.png"), frame)
    return folder


class _SquareDetector:
    """Reports the square wherever a query covers it; records what it was asked."""

    def __init__(self) -> None:
        self.sliced_calls: list[int] = []
        self.window_calls: list[tuple[int, int]] = []

    def _found(self, window: Window, index: int) -> list[Detection]:
        x1, y1, x2, y2 = _square_box(index)
        wx1, wy1, wx2, wy2 = window.box
        inside = x1 >= wx1 and y1 >= wy1 and x2 <= wx2 and y2 <= wy2
        return [Detection((x1, y1, x2, y2), 0.9, 22, "zebra")] if inside else []

    def detect_sliced(self, frame: np.ndarray, context: FrameContext) -> list[Detection]:
        self.sliced_calls.append(context.index)
        return self._found(Window(0, 0, frame.shape[1], frame.shape[0]), context.index)

    def detect_windows(self, frame: np.ndarray, windows: list[Window], context: FrameContext) -> list[list[Detection]]:
        self.window_calls.append((context.index, len(windows)))
        return [self._found(w, context.index) for w in windows]


def _iou(a, b) -> float:
    iw = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    ih = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = iw * ih
    return inter / ((a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter)


def _last_frame_box(rows: np.ndarray) -> tuple[float, float, float, float]:
    last = rows[rows[:, 0] == FRAMES]
    assert len(last) == 1, f"expected one track on the last frame, got {last}"
    x, y, w, h = last[0, 2:6]
    return (x, y, x + w, y + h)


def test_wildlive_detects_only_in_its_planned_windows_after_the_first_full_scan(moving_square):
    detector = _SquareDetector()
    seen: list[int] = []
    run = run_pipeline(FolderSource(moving_square), detector, TrackerSpec("wildlive", 1),
                       on_frame=lambda result: seen.append(result.index))  # fmt: skip
    assert seen == list(range(1, FRAMES + 1))
    assert detector.sliced_calls == [1]
    assert detector.window_calls == [(i, 1) for i in range(2, FRAMES + 1)]
    assert run.frames == FRAMES and run.full_scans == 1
    assert run.windows_per_frame == pytest.approx((FRAMES - 1) / FRAMES)
    assert run.rows.shape[1] == 10
    assert _iou(_last_frame_box(run.rows), _square_box(FRAMES)) > 0.8
    assert run.fps == pytest.approx(run.frames / (run.decode_s + run.detect_s + run.track_s))


def test_baselines_get_sliced_full_frame_detections_every_frame(moving_square):
    detector = _SquareDetector()
    run = run_pipeline(FolderSource(moving_square), detector, TrackerSpec("sort"))
    assert detector.sliced_calls == list(range(1, FRAMES + 1))
    assert detector.window_calls == []
    assert run.full_scans == FRAMES and run.windows_per_frame == 0
    assert _iou(_last_frame_box(run.rows), _square_box(FRAMES)) > 0.8


def test_max_frames_stops_the_run(moving_square):
    detector = _SquareDetector()
    run = run_pipeline(FolderSource(moving_square), detector, TrackerSpec("ocsort"), max_frames=3)
    assert run.frames == 3 and detector.sliced_calls == [1, 2, 3]
    assert run.rows[:, 0].max(initial=0) <= 3


def test_tracker_specs_parse_and_reject_bad_names():
    assert parse_tracker_spec("wildlive-4w") == TrackerSpec("wildlive", 4)
    assert parse_tracker_spec("wildlive-24") == TrackerSpec("wildlive", 24)
    assert parse_tracker_spec("bytetrack").label == "bytetrack"
    for bad in ("wildlive-xw", "deepsort"):
        with pytest.raises(ValueError, match="tracker"):
            parse_tracker_spec(bad)
    with pytest.raises(ValueError, match="windows"):
        TrackerSpec("wildlive", 0)
    with pytest.raises(ValueError, match="window count"):
        TrackerSpec("sort", 4)


def _row(tracker, resolution, model, frames, fps, mota=math.nan, idf1=math.nan, against="none"):
    return BenchRow("s", resolution, model, tracker, frames, fps, 0.0, 0.0, 0.0, 0.0, 0, against, mota, idf1)


def test_table_pools_fps_from_the_speed_model_and_averages_scores_from_the_accuracy_model():
    rows = [
        _row("sort", "4k", "yolo", 10, 10.0),  # 1 s
        _row("sort", "4k", "yolo", 30, 10.0),  # 3 s: pooled 40 frames / 4 s = 10 fps
        _row("sort", "4k", "sim-gt", 30, 500.0, mota=0.5, idf1=0.6, against="truth"),
        _row("sort", "4k", "sim-gt", 30, 500.0, mota=0.7, idf1=0.8, against="truth"),
        _row("wildlive-1w", "4k", "yolo", 20, 5.0),  # 4 s
        _row("wildlive-1w", "4k", "yolo", 20, 20.0),  # 1 s: 40 frames / 5 s = 8 fps
        _row("wildlive-1w", "4k", "sim-gt", 30, 500.0, mota=0.9, idf1=0.2, against="truth"),
        _row("wildlive-1w", "4k", "sim-gt", 30, 500.0, mota=0.1, idf1=0.4, against="reference"),
    ]
    table = markdown_table(rows, "yolo", "sim-gt", ["wildlive-1w", "sort", "ocsort"], ["4k", "hd"])
    lines = table.splitlines()
    assert lines[0] == "| Tracker | 4K fps | 4K MOTA | 4K IDF1 | HD fps | HD MOTA | HD IDF1 |"
    assert lines[2] == "| wildlive-1w | 8.00 | 90.00 | 20.00 | – | – | – |"
    assert lines[3] == "| sort | 10.00 | 60.00 | 70.00 | – | – | – |"
    assert lines[4] == "| ocsort | – | – | – | – | – | – |"


def test_plot_draws_every_tracker_and_rejects_an_empty_plot(tmp_path):
    path = draw_fps_idf1_plot({"a": {"4k": (2.0, 0.5), "hd": (20.0, 0.7)}, "b": {"4k": (0.2, 0.6)}}, tmp_path / "p.png")
    image = cv2.imread(str(path))
    assert image is not None and image.shape == (700, 1100, 3)
    colours = {tuple(int(v) for v in px) for px in image.reshape(-1, 3)[::7]}
    assert (180, 119, 31) in colours and (14, 127, 255) in colours
    with pytest.raises(ValueError, match="nothing to plot"):
        draw_fps_idf1_plot({"a": {"4k": (math.nan, 0.5)}}, tmp_path / "q.png")


def _clear_mota(truth: np.ndarray, tracks: np.ndarray, threshold: float) -> float:
    """MOTA by Bernardin & Stiefelhagen (2008), written out here, not taken from the project: a truth id keeps
    last frame's track where they still overlap, the rest are paired by the Hungarian method on IoU."""
    from scipy.optimize import linear_sum_assignment

    truth = truth[truth[:, 6] >= 1]
    errors, last = 0, {}
    for frame in np.unique(np.concatenate([truth[:, 0], tracks[:, 0]])):
        gt, pred = truth[truth[:, 0] == frame], tracks[tracks[:, 0] == frame]
        iou = mot_iou(gt, pred)
        pairs = []
        for i, j in ((i, j) for i in range(len(gt)) for j in range(len(pred))):
            if last.get(gt[i, 1]) == pred[j, 1] and iou[i, j] >= threshold:
                pairs.append((i, j))
        free_gt = [i for i in range(len(gt)) if i not in {p[0] for p in pairs}]
        free_pred = [j for j in range(len(pred)) if j not in {p[1] for p in pairs}]
        cost = np.where(iou[np.ix_(free_gt, free_pred)] >= threshold, 1 - iou[np.ix_(free_gt, free_pred)], 1e6)
        for r, c in zip(*linear_sum_assignment(cost)):
            if cost[r, c] < 1e6:
                pairs.append((free_gt[r], free_pred[c]))
        for i, j in pairs:
            errors += gt[i, 1] in last and last[gt[i, 1]] != pred[j, 1]
            last[gt[i, 1]] = pred[j, 1]
        errors += (len(gt) - len(pairs)) + (len(pred) - len(pairs))
    return 1.0 - errors / len(truth)


def _idf1(truth: np.ndarray, tracks: np.ndarray, threshold: float) -> float:
    """IDF1 by Ristani et al. (2016): the one-to-one pairing of truth and track ids that maximises the frames
    on which they overlap by ``threshold``, as 2 IDTP / (truth boxes + track boxes)."""
    from scipy.optimize import linear_sum_assignment

    truth = truth[truth[:, 6] >= 1]
    gt_ids, pred_ids = np.unique(truth[:, 1]), np.unique(tracks[:, 1])
    together = np.zeros((len(gt_ids), len(pred_ids)))
    for frame in np.unique(truth[:, 0]):
        gt, pred = truth[truth[:, 0] == frame], tracks[tracks[:, 0] == frame]
        for i, j in zip(*np.nonzero(mot_iou(gt, pred) >= threshold)):
            together[np.searchsorted(gt_ids, gt[i, 1]), np.searchsorted(pred_ids, pred[j, 1])] += 1
    rows, cols = linear_sum_assignment(-together)
    return 2 * together[rows, cols].sum() / (len(truth) + len(tracks))


def _bench(out, cache, *extra):
    cmd = [sys.executable, str(SCRIPT), "--quick", "--scenarios", "herd_crossing", "--frames", "3",
           "--cache", str(cache), "--out", str(out), "--json", str(out / "bench.json"), *extra]  # fmt: skip
    return subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=240)


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("cache")


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory, cache):
    out = tmp_path_factory.mktemp("quick")
    return out, _bench(out, cache, "--models", "sim-gt")


def test_script_runs_the_quick_suite_with_sim_gt_and_writes_json_markdown_and_png(quick_run, cache):
    out, done = quick_run
    assert done.returncode == 0, done.stderr[-3000:]
    assert "rendering herd_crossing at hd" in done.stderr
    assert "[1/9] herd_crossing hd sim-gt wildlive-1w" in done.stderr
    result = json.loads((out / "bench.json").read_text())
    assert result == json.loads((out / "results.json").read_text())
    assert [r["tracker"] for r in result["runs"]] == LABELS
    (scene,) = cache.glob("herd_crossing-hd-3f-*")
    truth = np.loadtxt(scene / "gt" / "gt.txt", delimiter=",", ndmin=2)
    for run in result["runs"]:
        assert run["frames"] == 3 and run["fps"] > 0 and run["scored_against"] == "truth"
        tracks = np.loadtxt(out / "tracks" / f"herd_crossing-hd-sim-gt-{run['tracker']}.txt", delimiter=",", ndmin=2)
        for threshold, mota, idf1 in ((0.5, "mota", "idf1"), (0.1, "mota_iou01", "idf1_iou01")):
            expected = _clear_mota(truth, tracks, threshold), _idf1(truth, tracks, threshold)
            assert (run[mota], run[idf1]) == pytest.approx(expected, abs=1e-9), (run["tracker"], threshold)
        assert 0 < run["hota"] <= 1
    table = (out / "table.md").read_text()
    assert "| Tracker | HD fps | HD MOTA | HD IDF1 |" in table and table.strip() in done.stdout
    for label in LABELS:
        assert f"| {label} | " in table
    image = cv2.imread(str(out / "fps_idf1.png"))
    assert image is not None and image.shape == (700, 1100, 3)
    assert len(list((out / "tracks").glob("*.txt"))) == len(LABELS)


def _mot_dataset(folder, frames_folder):
    """A MOT-format sequence: img1/ frames and gt/gt.txt, built from the moving square."""
    (folder / "img1").mkdir(parents=True)
    (folder / "gt").mkdir()
    lines = []
    for index in range(1, 4):
        (folder / "img1" / f"{index:06d}.png").write_bytes((frames_folder / f"{index:06d}.png").read_bytes())
        x1, y1, x2, y2 = _square_box(index)
        lines.append(f"{index},1,{x1},{y1},{x2 - x1},{y2 - y1},1,1,1")
    (folder / "gt" / "gt.txt").write_text("\n".join(lines) + "\n")
    return folder


@pytest.mark.slow  # a real ONNX model over a scene and a dataset: about 10 s on an idle machine
def test_script_times_an_onnx_model_on_the_cached_scene_and_a_dataset(tmp_path, cache, quick_run, moving_square):
    model = shared_file("models/yolo11n-320-fp32.onnx")
    assert quick_run[1].returncode == 0  # it rendered the scene into the cache
    dataset = _mot_dataset(tmp_path / "square-seq", moving_square)
    done = _bench(tmp_path, cache, "--models", f"sim-gt,{model}", "--windows", "1", "--baselines", "sort",
                  "--dataset", str(dataset))  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    assert "rendering" not in done.stderr
    result = json.loads((tmp_path / "bench.json").read_text())
    assert result["speed_model"] == "yolo11n-320-fp32" and result["accuracy_model"] == "sim-gt"
    runs = [(r["sequence"], r["resolution"], r["model"], r["tracker"]) for r in result["runs"]]
    assert sorted(runs) == [
        ("herd_crossing", "hd", "sim-gt", "sort"), ("herd_crossing", "hd", "sim-gt", "wildlive-1w"),
        ("herd_crossing", "hd", "yolo11n-320-fp32", "sort"), ("herd_crossing", "hd", "yolo11n-320-fp32", "wildlive-1w"),
        ("square-seq", "1280x720", "yolo11n-320-fp32", "sort"), ("square-seq", "1280x720", "yolo11n-320-fp32", "wildlive-1w"),
    ]  # fmt: skip
    on_dataset = [r for r in result["runs"] if r["sequence"] == "square-seq"]
    assert all(r["scored_against"] == "truth" and r["frames"] == 3 for r in on_dataset)
    timed = {
        r["tracker"]: r for r in result["runs"] if r["model"] == "yolo11n-320-fp32" and r["sequence"] == "herd_crossing"
    }
    assert timed["sort"]["detect_s"] > 0 and timed["sort"]["full_scans"] == 3
    assert result["table"]["sort"]["hd"]["fps"] == pytest.approx(timed["sort"]["fps"])
    sim = {r["tracker"]: r for r in result["runs"] if r["model"] == "sim-gt"}
    assert result["table"]["sort"]["hd"]["idf1"] == pytest.approx(sim["sort"]["idf1"])


def test_script_rejects_a_missing_model(tmp_path, cache):
    done = _bench(tmp_path, cache, "--models", str(tmp_path / "none.onnx"))
    assert done.returncode != 0 and "no such ONNX file" in done.stderr
