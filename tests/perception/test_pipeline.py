import math
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from perception.baselines import baseline_factory, make_baseline
from perception.detection import FrameContext
from perception.evaluation import evaluate_arrays
from perception.frames import FolderSource, VideoFileSource
from perception.motio import read_mot
from perception.pipeline import PipelineConfig, TrackingPipeline, TrackingRun
from perception.pipeline import pipeline as pipeline_module
from perception.tracker import TrackerConfig
from perception.types import WindowKind
from sim.gt_detector import SceneTruth, SimGtConfig, SimGtDetector
from tests.perception.tracker_scenes import Scene, write_scene

# Fast animals (up to 10 px a frame), so that a detection applied where the tracks are now instead of on its
# own frame misses them: at lag 2 that drops MOTA below 0 on this scene.
ANIMALS = [
    (120, 100, 30, 14, 7.5, 2.5), (400, 300, 26, 16, -5, 2.5), (700, 180, 34, 15, 5, -2.5), (1100, 90, 28, 14, -7.5, 5),
    (200, 600, 30, 18, 10, -2.5), (900, 500, 24, 14, -10, -5), (1150, 650, 30, 16, -7.5, -2.5), (640, 420, 28, 15, 2.5, 7.5),
]  # fmt: skip
FRAMES = 60
NOISE = SimGtConfig(miss_rate=0.1, false_positive_rate=0.02, box_jitter_px=3.0)


@pytest.fixture(scope="module")
def scene_dir(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("pipeline_scene")
    write_scene(Scene(1280, 720, ANIMALS, seed=5), root, FRAMES, video=True)
    return root


def sim_gt(scene_dir: Path) -> SimGtDetector:
    return SimGtDetector(SceneTruth(scene_dir), NOISE)


def track(scene_dir: Path, config: PipelineConfig, tracker: TrackerConfig | None = None, make_tracker=None):
    pipeline = TrackingPipeline(sim_gt(scene_dir), tracker, config, make_tracker=make_tracker)
    indices = []
    with pipeline.open(scene_dir / "video.mp4") as source:
        run = pipeline.track(source, TrackingRun(keep_rows=True, on_frame=lambda result: indices.append(result.index)))
    assert run.frames == len(indices) and not run.interrupted
    return run.rows, indices, pipeline


def scores(scene_dir: Path, rows: np.ndarray) -> tuple[float, float]:
    metrics = evaluate_arrays(read_mot(scene_dir / "gt" / "gt.txt"), rows)
    return metrics.mota, metrics.idf1


def test_synchronous_pipeline_tracks_the_scene(scene_dir):
    rows, indices, pipeline = track(scene_dir, PipelineConfig(threaded=False))
    assert indices == list(range(1, FRAMES + 1))
    mota, idf1 = scores(scene_dir, rows)
    assert mota >= 0.8 and idf1 >= 0.8
    assert pipeline.stats.frames == FRAMES and pipeline.stats.detection_jobs == FRAMES
    # Frame 1 waits for its full scan (start-up); every later frame is steady state.
    assert len(pipeline.stats.startup_latencies_s) == 1 and len(pipeline.stats.latencies_s) == FRAMES - 1


@pytest.mark.parametrize("rate", [0.25, 0.3, 0.5, 1.0, 4.0])
def test_the_default_threaded_pipeline_reproduces_the_synchronous_one_exactly(scene_dir, rate):
    # At half a window a frame, a job every other frame with one window (at a quarter, every fourth); at 0.3,
    # one window every 3 1/3 frames, a plan every frame, most of them empty and applied with no detections, as
    # the synchronous loop applies such a frame.
    tracker = TrackerConfig(windows_per_frame=rate)
    sync, _, _ = track(scene_dir, PipelineConfig(threaded=False), tracker)
    threaded, _, pipeline = track(scene_dir, PipelineConfig(), tracker)
    every = {0.25: 4, 0.5: 2}.get(rate, 1)
    assert pipeline.stats.applied_lags == [0] * len(range(1, FRAMES + 1, every))
    np.testing.assert_array_equal(sync, threaded)


@pytest.mark.parametrize("lag", [1, 2, 4])
def test_late_detections_keep_accuracy_within_a_hundredth_of_synchronous(scene_dir, lag):
    sync = scores(scene_dir, track(scene_dir, PipelineConfig(threaded=False))[0])
    rows, _, pipeline = track(
        scene_dir, PipelineConfig(deterministic=True, detection_lag_frames=lag, detect_every_frames=1)
    )
    late = scores(scene_dir, rows)
    # Frame 1's full scan is waited for; every later detection is applied exactly `lag` frames after its frame.
    assert pipeline.stats.applied_lags == [0] + [lag] * (FRAMES - 1 - lag)
    assert late[0] >= sync[0] - 0.01 and late[1] >= sync[1] - 0.01, (sync, late)


def test_deterministic_runs_repeat_exactly(scene_dir):
    config = PipelineConfig(deterministic=True, detection_lag_frames=2, detect_every_frames=2)
    first, _, pipeline = track(scene_dir, config)
    second, _, _ = track(scene_dir, config)
    np.testing.assert_array_equal(first, second)
    assert pipeline.stats.detection_jobs == FRAMES // 2


@pytest.mark.parametrize("rate", [0.5, 1, 2])
def test_a_job_every_other_frame_detects_as_many_windows_as_the_synchronous_loop(scene_dir, rate):
    tracker = TrackerConfig(windows_per_frame=rate, cut_sighting_windows=False)
    sync = track(scene_dir, PipelineConfig(threaded=False), tracker)[2].stats
    threaded = track(scene_dir, PipelineConfig(detect_every_frames=2), tracker)[2].stats
    assert threaded.detection_jobs == FRAMES // 2
    # Frame 1's full scan, then the windows of frames 2-60; the threaded loop's last job (frame 59) carries
    # frames 58 and 59.
    assert sync.windows_detected == 1 + math.floor((FRAMES - 1) * rate)
    assert threaded.windows_detected == 1 + math.floor((FRAMES - 2) * rate)


class UnevenDetector:
    """A detector that takes a random 0-40 ms a call, as one sharing its cores with other work does."""

    def __init__(self, detector, seed: int) -> None:
        self.detector, self.random = detector, np.random.default_rng(seed)

    def _pause(self) -> None:
        time.sleep(self.random.uniform(0.0, 0.04))

    def detect_windows(self, frame, windows, context):
        self._pause()
        return self.detector.detect_windows(frame, windows, context)

    def detect_sliced(self, frame, context):
        self._pause()
        return self.detector.detect_sliced(frame, context)


def test_the_default_pipeline_tracks_alike_however_slow_its_detector(scene_dir):
    fast, _, pipeline = track(scene_dir, PipelineConfig())
    assert pipeline.stats.detection_jobs == FRAMES  # a window a frame at this size
    slow = TrackingPipeline(UnevenDetector(sim_gt(scene_dir), seed=3), None, PipelineConfig())
    with slow.open(scene_dir / "video.mp4") as source:
        run = slow.track(source, TrackingRun(keep_rows=True))
    np.testing.assert_array_equal(fast, run.rows)


def test_free_running_at_one_frame_per_detection_applies_every_frame_on_its_own_frame(scene_dir):
    sync = scores(scene_dir, track(scene_dir, PipelineConfig(threaded=False))[0])
    free1 = PipelineConfig(deterministic=False, max_frames_per_detection=1, min_frames_per_detection=1)
    rows, _, pipeline = track(scene_dir, free1)
    assert pipeline.stats.detection_jobs == FRAMES and set(pipeline.stats.applied_lags) == {0}
    free = scores(scene_dir, rows)
    assert free[0] >= sync[0] - 0.01 and free[1] >= sync[1] - 0.01, (sync, free)


def test_free_running_pipeline_yields_every_frame_and_never_drops_a_detection(scene_dir):
    config = PipelineConfig(deterministic=False)
    rows, indices, pipeline = track(scene_dir, config)
    assert indices == list(range(1, FRAMES + 1))
    assert pipeline.tracker.dropped_detections == 0
    assert pipeline.stats.applied_lags and max(pipeline.stats.applied_lags) <= config.max_frames_per_detection - 1
    mota, idf1 = scores(scene_dir, rows)
    assert mota >= 0.7 and idf1 >= 0.7


def test_free_running_detection_jobs_keep_their_minimum_spacing(scene_dir):
    pipeline = TrackingPipeline(
        sim_gt(scene_dir), None, PipelineConfig(deterministic=False, min_frames_per_detection=3)
    )
    with pipeline.open(scene_dir / "video.mp4") as source:
        submitted = [result.index for result in pipeline.run(source) if result.windows]
    assert submitted[0] == 1 and len(submitted) == pipeline.stats.detection_jobs
    assert min(np.diff(submitted)) >= 3 and len(submitted) >= FRAMES // 6


def test_steady_state_counts_only_the_frames_after_the_first_full_scan(scene_dir):
    _, _, pipeline = track(scene_dir, PipelineConfig())
    stats = pipeline.stats
    assert stats.steady_frames == stats.frames - len(stats.startup_latencies_s) > 0
    assert 0 < stats.steady_s <= stats.wall_s and stats.steady_fps == stats.steady_frames / stats.steady_s


class FailingDetector:
    def detect_windows(self, frame, windows, context):
        raise RuntimeError("detector exploded")

    def detect_sliced(self, frame, context):
        raise RuntimeError("detector exploded")


class SlowDetector(SimGtDetector):
    def detect_windows(self, frame, windows, context):
        time.sleep(0.05)
        return super().detect_windows(frame, windows, context)


def test_a_slow_detector_is_waited_for_so_detections_do_not_thin_out(scene_dir):
    detector = SlowDetector(SceneTruth(scene_dir), NOISE)
    config = PipelineConfig(deterministic=False, max_frames_per_detection=3)
    pipeline = TrackingPipeline(detector, None, config)
    with pipeline.open(scene_dir / "video.mp4") as source:
        assert len(list(pipeline.run(source))) == FRAMES
    # The job of frame n is waited for at frame n + 3, before that frame is tracked: 2 tracked frames late.
    assert max(pipeline.stats.applied_lags) <= 2
    assert pipeline.stats.detection_jobs >= FRAMES // 3


@pytest.mark.parametrize("config", [PipelineConfig(threaded=False), PipelineConfig()], ids=["sync", "threaded"])
def test_a_detector_error_reaches_the_caller(scene_dir, config):
    pipeline = TrackingPipeline(FailingDetector(), None, config)
    with VideoFileSource(scene_dir / "video.mp4") as source, pytest.raises(RuntimeError, match="exploded"):
        list(pipeline.run(source))


def test_stopping_early_ends_the_threads(scene_dir):
    pipeline = TrackingPipeline(sim_gt(scene_dir), None, PipelineConfig())
    with VideoFileSource(scene_dir / "video.mp4") as source:
        results = pipeline.run(source)
        for result in results:
            if result.index == 5:
                break
        results.close()
    assert pipeline.stats.frames == 5


def test_a_lag_beyond_the_trackers_history_is_refused():
    with pytest.raises(ValueError, match="max_detection_lag_frames"):
        TrackingPipeline(
            None, TrackerConfig(max_detection_lag_frames=2), PipelineConfig(deterministic=True, detection_lag_frames=3)
        )


class EveryOtherFrame(FolderSource):
    """The scene's frames with every second one lost, as a source that failed to decode them reports them."""

    def __iter__(self):
        for index, seconds, frame in super().__iter__():
            if index % 2:
                yield index, seconds, frame


@pytest.mark.parametrize("threaded", [False, True], ids=["sync", "threaded"])
def test_full_scans_follow_the_frames_tracked_not_the_source_indices(scene_dir, tmp_path, threaded):
    folder = tmp_path / "frames"
    folder.mkdir()
    with VideoFileSource(scene_dir / "video.mp4") as source:
        for index, _, frame in source:
            cv2.imwrite(str(folder / f"{index:06d}.png"), frame)
    config = PipelineConfig(threaded=threaded, deterministic=True, detection_lag_frames=0, detect_every_frames=1)
    pipeline = TrackingPipeline(sim_gt(scene_dir), TrackerConfig(reinit_interval=4), config)
    full = [
        n
        for n, result in enumerate(pipeline.run(EveryOtherFrame(folder)), start=1)
        if any(w.kind is WindowKind.FULL for w in result.windows)
    ]
    assert full == list(range(1, FRAMES // 2 + 1, 4))


def test_per_frame_statistics_stay_bounded_on_a_long_run(scene_dir, monkeypatch):
    monkeypatch.setattr(pipeline_module, "STATS_HISTORY", 10)
    _, _, pipeline = track(scene_dir, PipelineConfig(threaded=False))
    stats = pipeline.stats
    assert stats.frames == FRAMES
    assert 10 <= len(stats.latencies_s) < 20 and 10 <= len(stats.applied_lags) < 20


class Recording:
    """A detector passing another's answers on, noting the frame context of every call."""

    def __init__(self, detector) -> None:
        self.detector = detector
        self.contexts: list[FrameContext] = []

    def detect_windows(self, frame, windows, context):
        self.contexts.append(context)
        return self.detector.detect_windows(frame, windows, context)

    def detect_sliced(self, frame, context):
        self.contexts.append(context)
        return self.detector.detect_sliced(frame, context)


@pytest.mark.parametrize("config", [PipelineConfig(threaded=False), PipelineConfig()], ids=["sync", "threaded"])
def test_the_detector_is_told_each_frames_index_and_time_with_the_call(scene_dir, config):
    detector = Recording(sim_gt(scene_dir))
    pipeline = TrackingPipeline(detector, None, config)
    with VideoFileSource(scene_dir / "video.mp4") as source:
        times = {result.index: result.seconds for result in pipeline.run(source) if result.windows}
    assert [c.index for c in detector.contexts] == sorted(times) and detector.contexts[0].index == 1
    assert all(c.seconds == times[c.index] for c in detector.contexts)


def test_a_baseline_in_the_pipeline_tracks_what_it_would_track_on_the_whole_frames_detections(scene_dir):
    """The adapter hands the baseline the sliced detections of every whole frame, and reports its boxes."""
    rows, indices, pipeline = track(
        scene_dir, PipelineConfig(threaded=False), make_tracker=baseline_factory("bytetrack")
    )
    assert indices == list(range(1, FRAMES + 1)) and pipeline.stats.detection_jobs == FRAMES
    detector, baseline, direct = sim_gt(scene_dir), make_baseline("bytetrack"), []
    with VideoFileSource(scene_dir / "video.mp4") as source:
        for index, seconds, frame in source:
            found = detector.detect_sliced(frame, FrameContext(index, seconds))
            boxes = np.array([[*d.box, d.score] for d in found]).reshape(-1, 5)
            direct += [
                [index, i, x1, y1, x2 - x1, y2 - y1, s] for x1, y1, x2, y2, i, s in baseline.update_scored(boxes)
            ]
    assert len(rows) == len(direct) > 0
    np.testing.assert_allclose(rows[:, :7], np.array(direct), rtol=0, atol=1e-9)
    assert scores(scene_dir, rows)[0] >= 0.5


def test_a_baseline_cannot_run_threaded(scene_dir):
    pipeline = TrackingPipeline(sim_gt(scene_dir), None, PipelineConfig(), make_tracker=baseline_factory("sort"))
    with VideoFileSource(scene_dir / "video.mp4") as source, pytest.raises(ValueError, match="threaded=False"):
        list(pipeline.run(source))


@pytest.mark.parametrize("make_tracker", [None, baseline_factory("ocsort")], ids=["wildlive", "ocsort"])
def test_a_second_run_starts_from_a_fresh_tracker(scene_dir, make_tracker):
    pipeline = TrackingPipeline(sim_gt(scene_dir), None, PipelineConfig(threaded=False), make_tracker=make_tracker)
    runs = []
    for _ in range(2):
        with VideoFileSource(scene_dir / "video.mp4") as source:
            runs.append(pipeline.track(source, TrackingRun(keep_rows=True), max_frames=20))
    assert runs[0].frames == runs[1].frames == 20 and len(runs[0].rows)
    np.testing.assert_array_equal(runs[0].rows, runs[1].rows)
