import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from autonomy.cli import main
from perception.evaluation import evaluate_files
from perception.frames import open_source
from perception.motio import read_mot
from perception.pipeline import PipelineConfig, TrackingPipeline
from perception.tracker import TrackerConfig
from sim.gt_detector import load_sim_gt
from tests.perception.tracker_scenes import Scene, write_scene

ANIMALS = [(120, 100, 30, 14, 3, 1), (400, 300, 26, 16, -2, 1), (300, 180, 34, 15, 2, -1), (520, 90, 28, 14, -3, 2)]
SUMMARY_KEYS = {
    "status",
    "frames",
    "seconds",
    "fps",
    "tracks_confirmed",
    "windows_per_frame",
    "model",
    "tracker",
    "decode_errors",
    "sim_gt",
}
PIPELINE_KEYS = {"pipeline", "steady_fps", "detection_jobs", "latency_p99_ms", "coverage_period_frames", "blank_frames"}
NOISE = "miss_rate=0.1&false_positive_rate=0.02&box_jitter_px=3"


@pytest.fixture(scope="module")
def scene_dir(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("scene")
    write_scene(Scene(640, 480, ANIMALS, seed=21), root, 40)
    return root


def track(args) -> int:
    return main(["track", *map(str, args)])


def test_sim_gt_run_writes_mot_rows_and_a_summary_that_says_sim_gt(scene_dir, tmp_path):
    model = f"sim-gt:{scene_dir}?box_jitter_px=1"
    assert track([scene_dir / "frames", "--model", model, "--windows", "1", "--out", tmp_path]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert SUMMARY_KEYS <= set(summary)
    assert summary["sim_gt"] is True and summary["frames"] == 40 and summary["tracker"] == "wildlive"
    assert summary["status"] == "ok" and "error" not in summary
    assert summary["windows_per_frame"] == 1 and summary["tracks_confirmed"] >= 4 and summary["decode_errors"] == 0
    lines = (tmp_path / "tracks.txt").read_text().splitlines()
    assert all(len(line.split(",")) == 10 and line.endswith(",-1,-1,-1") for line in lines)
    metrics = evaluate_files(scene_dir / "gt" / "gt.txt", tmp_path / "tracks.txt", iou_threshold=0.5)
    assert metrics.mota >= 0.8 and metrics.idf1 >= 0.8


def test_render_writes_an_annotated_video(scene_dir, tmp_path):
    assert (
        track(
            [scene_dir / "frames", "--model", f"sim-gt:{scene_dir}", "--out", tmp_path, "--render", "--max-frames", "8"]
        )
        == 0
    )
    frames = list(open_source(tmp_path / "annotated.mp4"))
    assert len(frames) == 8 and frames[0][2].shape == (480, 640, 3)
    first_input = list(open_source(scene_dir / "frames"))[0][2]
    assert np.abs(frames[0][2].astype(int) - first_input).max() > 100, "annotations must be drawn"


def test_unopenable_source_names_it_and_the_summary_says_the_run_failed(tmp_path, capsys):
    assert track([tmp_path / "nowhere.mp4", "--model", "x.onnx", "--out", tmp_path]) == 2
    assert "nowhere.mp4" in capsys.readouterr().err
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == "failed" and "nowhere.mp4" in summary["error"] and "\n" not in summary["error"]
    assert SUMMARY_KEYS <= set(summary) and summary["frames"] == 0


def test_a_source_with_no_decodable_frame_is_a_failed_run(tmp_path, scene_dir, capsys):
    frames = tmp_path / "frames"
    frames.mkdir()
    for name in ("000001.png", "000002.png"):
        (frames / name).write_bytes(b"not an image")
    out = tmp_path / "out"
    assert track([frames, "--model", f"sim-gt:{scene_dir}", "--out", out]) == 2
    assert "no frame could be decoded" in capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed" and "no frame could be decoded" in summary["error"]
    assert summary["decode_errors"] == 2 and summary["frames"] == 0


def test_a_detector_failing_mid_run_is_a_failed_run_with_the_frames_done(tmp_path, scene_dir, capsys):
    """The scene's truth stops at frame 12: the simulated detector fails on frame 13 with one line."""
    scene = tmp_path / "scene"
    (scene / "masks").mkdir(parents=True)
    (scene / "gt").mkdir()
    (scene / "gt" / "gt.txt").write_text((scene_dir / "gt" / "gt.txt").read_text())
    for index in range(1, 13):
        name = f"{index:06d}.png"
        (scene / "masks" / name).write_bytes((scene_dir / "masks" / name).read_bytes())
    out = tmp_path / "out"
    assert track([scene_dir / "frames", "--model", f"sim-gt:{scene}", "--sync", "--out", out]) == 2
    err = capsys.readouterr().err
    assert "000013.png" in err and "Traceback" not in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed" and "000013.png" in summary["error"] and summary["frames"] == 12
    assert read_mot(out / "tracks.txt")[:, 0].max() == 12


def test_the_summary_gives_the_window_rate_the_frame_size_resolved_when_none_was_configured(scene_dir, tmp_path):
    # No --windows and an empty tracker.windows_per_frame: a 640x480 frame gets one window a frame.
    assert track([scene_dir / "frames", "--model", f"sim-gt:{scene_dir}", "--out", tmp_path]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["windows_per_frame"] == 1.0


def test_bad_model_and_bad_windows_are_one_line_errors(scene_dir, tmp_path, capsys):
    assert track([scene_dir / "frames", "--model", tmp_path / "absent.onnx", "--out", tmp_path]) == 2
    assert "absent.onnx" in capsys.readouterr().err
    assert track([scene_dir / "frames", "--model", f"sim-gt:{scene_dir}", "--windows", "0", "--out", tmp_path]) == 2
    assert "--windows 0" in capsys.readouterr().err


def test_undecodable_frame_is_counted_and_tracking_continues(scene_dir, tmp_path):
    frames = tmp_path / "frames"
    frames.mkdir()
    for path in sorted((scene_dir / "frames").iterdir())[:12]:
        (frames / path.name).write_bytes(path.read_bytes())
    (frames / "000006.png").write_bytes(b"corrupt")
    out = tmp_path / "out"
    assert track([frames, "--model", f"sim-gt:{scene_dir}", "--out", out]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["decode_errors"] == 1 and summary["frames"] == 11
    rows = read_mot(out / "tracks.txt")
    assert 6 not in rows[:, 0] and 12 in rows[:, 0]


def test_baselines_run_on_detections_and_on_video(scene_dir, tmp_path):
    gt = read_mot(scene_dir / "gt" / "gt.txt")
    det_file = tmp_path / "det.txt"
    det_file.write_text("".join(f"{int(r[0])},-1,{r[2]},{r[3]},{r[4]},{r[5]},0.9\n" for r in gt))
    for name in ("sort", "bytetrack", "ocsort"):
        out = tmp_path / name
        assert track(["--detections", det_file, "--tracker", name, "--out", out]) == 0
        summary = json.loads((out / "summary.json").read_text())
        assert summary["tracker"] == name and summary["frames"] == 40
        assert evaluate_files(scene_dir / "gt" / "gt.txt", out / "tracks.txt").mota > 0.9
    out = tmp_path / "video"
    assert track([scene_dir / "frames", "--model", f"sim-gt:{scene_dir}", "--tracker", "sort", "--out", out]) == 0
    assert json.loads((out / "summary.json").read_text())["sim_gt"] is True
    assert track(["--detections", det_file, "--out", out]) == 2


def test_sigint_writes_valid_outputs_for_the_frames_done(tmp_path):
    root = tmp_path / "long"
    write_scene(Scene(160, 120, [(40, 60, 12, 6, 0.05, 0)], seed=3), root, 600, video=True)
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    proc = subprocess.Popen(
        [sys.executable, "-c", "import sys; from autonomy.cli import main; sys.exit(main(sys.argv[1:]))",
         "track", str(root / "video.mp4"), "--model", f"sim-gt:{root}", "--out", str(out)],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    # The sim-gt warning is logged just before the frame loop starts.
    for line in proc.stderr:
        if "simulated ground-truth detector" in line:
            break
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    proc.communicate(timeout=60)
    assert proc.returncode == 130
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is True and summary["status"] == "interrupted" and 0 < summary["frames"] < 600
    rows = read_mot(out / "tracks.txt")
    assert len(rows) and rows[:, 0].max() <= summary["frames"]


def direct_sync_rows(scene_dir: Path, model: str) -> np.ndarray:
    """Confident tracks of a synchronous TrackingPipeline driven here, as MOT rows (x, y, w, h)."""
    pipeline = TrackingPipeline(load_sim_gt(model), TrackerConfig(), PipelineConfig(threaded=False))
    rows = []
    with open_source(scene_dir / "frames") as source:
        for result in pipeline.run(source):
            for t in result.tracks:
                if t.confident:
                    x1, y1, x2, y2 = t.box
                    rows.append([result.index, t.track_id, x1, y1, x2 - x1, y2 - y1, t.score, -1, -1, -1])
    return np.array(rows, dtype=np.float64).reshape(-1, 10)


def test_sync_gives_the_rows_of_a_synchronous_pipeline(scene_dir, tmp_path):
    model = f"sim-gt:{scene_dir}?{NOISE}"
    assert track([scene_dir / "frames", "--model", model, "--sync", "--out", tmp_path]) == 0
    rows = read_mot(tmp_path / "tracks.txt")
    expected = direct_sync_rows(scene_dir, model)
    assert rows.shape == expected.shape and len(rows) > 0
    # tracks.txt rounds boxes to hundredths and scores to ten-thousandths.
    np.testing.assert_allclose(rows, expected, rtol=0, atol=0.011)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert SUMMARY_KEYS | PIPELINE_KEYS <= set(summary)
    assert summary["pipeline"] == "sync" and summary["detection_jobs"] == 40 and summary["frames"] == 40


def test_threaded_default_tracks_every_frame_about_as_well_as_sync(scene_dir, tmp_path):
    model = f"sim-gt:{scene_dir}?{NOISE}"
    gt = scene_dir / "gt" / "gt.txt"
    assert track([scene_dir / "frames", "--model", model, "--sync", "--out", tmp_path / "sync"]) == 0
    assert track([scene_dir / "frames", "--model", model, "--out", tmp_path / "threaded"]) == 0
    summary = json.loads((tmp_path / "threaded" / "summary.json").read_text())
    assert SUMMARY_KEYS | PIPELINE_KEYS <= set(summary)
    assert summary["pipeline"] == "threaded" and summary["frames"] == 40 and summary["interrupted"] is False
    assert 1 <= summary["detection_jobs"] <= 40 and summary["steady_fps"] > 0
    rows = read_mot(tmp_path / "threaded" / "tracks.txt")
    assert sorted(set(rows[:, 0].astype(int))) == list(range(1, 41))
    assert len(np.unique(rows[:, :2], axis=0)) == len(rows), "each frame's tracks are written once"
    sync = evaluate_files(gt, tmp_path / "sync" / "tracks.txt", iou_threshold=0.5)
    threaded = evaluate_files(gt, tmp_path / "threaded" / "tracks.txt", iou_threshold=0.5)
    assert threaded.mota >= max(sync.mota - 0.1, 0.6), (sync.mota, threaded.mota)
    assert threaded.idf1 >= max(sync.idf1 - 0.1, 0.6), (sync.idf1, threaded.idf1)


@pytest.mark.timeout(60)
def test_max_frames_stops_the_threaded_pipeline_and_its_threads(tmp_path):
    root = tmp_path / "video_scene"
    write_scene(Scene(320, 240, ANIMALS[:2], seed=4), root, 30, video=True)
    before = set(threading.enumerate())
    out = tmp_path / "out"
    assert track([root / "video.mp4", "--model", f"sim-gt:{root}", "--max-frames", 5, "--out", out]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["pipeline"] == "threaded" and summary["frames"] == 5
    assert read_mot(out / "tracks.txt")[:, 0].max() <= 5
    assert [t.name for t in set(threading.enumerate()) - before if t.is_alive()] == []


def test_pipeline_config_section_is_used_and_checked(scene_dir, tmp_path, capsys):
    config = tmp_path / "sync.yaml"
    config.write_text("pipeline:\n  threaded: false\n")
    out = tmp_path / "out"
    assert (
        track(
            [
                scene_dir / "frames",
                "--model",
                f"sim-gt:{scene_dir}",
                "--config",
                config,
                "--max-frames",
                3,
                "--out",
                out,
            ]
        )
        == 0
    )
    assert json.loads((out / "summary.json").read_text())["pipeline"] == "sync"
    bad = tmp_path / "bad.yaml"
    bad.write_text("pipeline:\n  bogus: 1\n")
    assert track([scene_dir / "frames", "--model", f"sim-gt:{scene_dir}", "--config", bad, "--out", out]) == 2
    assert "pipeline.bogus" in capsys.readouterr().err


def test_without_model_a_missing_detector_model_is_one_line_naming_it(scene_dir, tmp_path, capsys):
    config = tmp_path / "config.yaml"
    config.write_text(f"detector:\n  model: {tmp_path / 'absent.onnx'}\n")
    code = track([scene_dir / "video.mp4", "--config", config, "--out", tmp_path / "out"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and str(tmp_path / "absent.onnx") in err[0] and "--model" in err[0], err
