"""PerceptionWorker: the tracking pipeline over frames from the LatestFrame slot, its failures and its threads."""

import queue
import threading
import time
from pathlib import Path

import cv2
import pytest

from autonomy.app.perception_worker import (
    CapturedFrame,
    LatestFrame,
    PerceptionFailure,
    PerceptionResult,
    PerceptionWorker,
)
from perception.frames import FrameSource
from perception.motio import read_mot
from perception.pipeline import PipelineConfig, TrackingPipeline
from perception.tracker import TrackerConfig
from perception.types import WindowKind
from sim.gt_detector import SceneTruth, SimGtConfig, SimGtDetector
from tests.autonomy.fault_injection import FailsOnCall
from tests.perception.tracker_scenes import Scene, write_scene

# x, y, rx, ry, vx, vy: slow enough to stay in view, far apart enough for windows smaller than the frame.
ANIMALS = [(150, 120, 26, 14, 3, 1), (900, 500, 24, 15, -3, 1.5), (600, 250, 28, 14, 2, -1), (1100, 150, 26, 16, -2, 2)]
FRAMES = 24
NOISE = SimGtConfig(miss_rate=0.1, false_positive_rate=0.02, box_jitter_px=2.0)


@pytest.fixture(scope="module")
def scene_dir(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("worker_scene")
    write_scene(Scene(1280, 720, ANIMALS, seed=3), root, FRAMES)
    return root


@pytest.fixture(scope="module")
def frames(scene_dir) -> list[CapturedFrame]:
    return [
        CapturedFrame(index, index / 30.0, cv2.imread(str(scene_dir / "frames" / f"{index:06d}.png"), cv2.IMREAD_COLOR))
        for index in range(1, FRAMES + 1)
    ]


def pipeline_threads(before: set[threading.Thread]) -> list[str]:
    """Names of the worker and pipeline threads alive now that were not before (other tests' are ignored)."""
    return [t.name for t in threading.enumerate() if t not in before and t.name in ("perception", "detect", "decode")]


class Worker:
    """A started worker over a sim-gt detector, its slot and what it delivered."""

    def __init__(
        self,
        detector: SimGtDetector,
        pipeline_config: PipelineConfig | None = None,
        tracker_config: TrackerConfig | None = None,
        wrap=None,
    ) -> None:
        self.threads_before = set(threading.enumerate())
        self.slot = LatestFrame()
        self.delivered: queue.Queue = queue.Queue()
        self.worker = PerceptionWorker(
            self.slot,
            wrap(detector) if wrap else detector,
            tracker_config or TrackerConfig(),
            self.delivered.put,
            pipeline_config=pipeline_config,
        ).start()

    def lockstep(self, frames: list[CapturedFrame]) -> list[PerceptionResult | PerceptionFailure]:
        """Each frame put once the previous one's result is back (none dropped); stops at a failure."""
        out = []
        for frame in frames:
            self.slot.put(frame)
            item = self.delivered.get(timeout=10.0)
            out.append(item)
            if isinstance(item, PerceptionFailure):
                break
        return out


def iou(a, b) -> float:
    x1, y1, x2, y2 = max(a[0], b[0]), max(a[1], b[1]), min(a[2], b[2]), min(a[3], b[3])
    inter = max(0.0, x2 - x1) * max(0.0, y2 - y1)
    return inter / ((a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter)


def wait_until_ended(worker: PerceptionWorker, timeout_s: float = 5.0) -> None:
    deadline = time.monotonic() + timeout_s
    while worker.alive and time.monotonic() < deadline:
        time.sleep(0.01)


def test_threaded_worker_tracks_every_frame_in_order_and_stop_ends_its_threads(scene_dir, frames):
    run = Worker(SimGtDetector(SceneTruth(scene_dir), NOISE))
    results = run.lockstep(frames)
    assert "detect" in pipeline_threads(run.threads_before), "the default pipeline detects in a thread of its own"
    run.worker.stop(timeout_s=5.0)

    assert all(isinstance(r, PerceptionResult) for r in results), results
    assert [r.frame.index for r in results] == list(range(1, FRAMES + 1))
    assert all(r.frame is f for r, f in zip(results, frames)), "each result carries its own captured frame"
    assert all(r.latency_s >= 0 for r in results) and run.worker.processed == FRAMES
    truth = read_mot(scene_dir / "gt" / "gt.txt")
    last = truth[truth[:, 0] == FRAMES]
    boxes = [(x, y, x + w, y + h) for x, y, w, h in last[:, 2:6]]
    confident = [t.box for t in results[-1].tracks if t.confident]
    assert len(boxes) == len(ANIMALS)
    assert all(max((iou(box, t) for t in confident), default=0.0) >= 0.5 for box in boxes), (boxes, confident)
    assert not run.worker.alive and pipeline_threads(run.threads_before) == []


def test_frames_put_faster_than_tracked_are_dropped_and_results_stay_in_order(scene_dir, frames):
    run = Worker(SimGtDetector(SceneTruth(scene_dir), NOISE))
    for frame in frames:
        run.slot.put(frame)
    run.slot.close()
    wait_until_ended(run.worker)
    assert not run.worker.alive, "a closed slot ends the worker"
    indices = []
    while not run.delivered.empty():
        item = run.delivered.get_nowait()
        assert isinstance(item, PerceptionResult), item
        indices.append(item.frame.index)
    assert indices == sorted(set(indices)) and indices[-1] == FRAMES
    assert len(indices) + run.slot.dropped == FRAMES
    assert pipeline_threads(run.threads_before) == []


@pytest.mark.parametrize("fail_on_call", [1, 5], ids=["full-scan", "detection-thread"])
def test_a_detector_error_is_reported_and_the_worker_ends_without_threads(scene_dir, frames, fail_on_call):
    run = Worker(SimGtDetector(SceneTruth(scene_dir), NOISE), wrap=lambda detector: FailsOnCall(detector, fail_on_call))
    results = run.lockstep(frames)
    failure = results[-1]
    assert isinstance(failure, PerceptionFailure), results
    assert failure.error == "RuntimeError: injected detector fault"
    assert 1 <= failure.frame_index <= FRAMES
    assert all(isinstance(r, PerceptionResult) for r in results[:-1])
    wait_until_ended(run.worker)
    assert not run.worker.alive and pipeline_threads(run.threads_before) == []
    assert run.delivered.empty(), "nothing is delivered after the failure"


class Frames(FrameSource):
    """Captured frames as a FrameSource under their camera indices."""

    def __init__(self, frames: list[CapturedFrame]) -> None:
        super().__init__()
        self.name, self.fps, self.frame_count = "frames", 30.0, len(frames)
        self.frames = frames

    def __iter__(self):
        for frame in self.frames:
            yield frame.index, frame.capture_time_s, frame.image


@pytest.mark.parametrize("step", [1, 2], ids=["every-frame", "every-other-frame"])
def test_synchronous_worker_matches_the_synchronous_pipeline(scene_dir, frames, step):
    """Camera frames the slot dropped (step 2) leave the tracker counting the frames it saw, as the pipeline does:
    its re-initialisation scans come every ``reinit_interval`` frames seen, not camera frames."""
    taken = frames[::step]
    config = PipelineConfig(threaded=False)
    tracker = TrackerConfig(reinit_interval=4)
    run = Worker(SimGtDetector(SceneTruth(scene_dir), NOISE), config, tracker)
    results = run.lockstep(taken)
    run.worker.stop(timeout_s=5.0)
    assert not run.worker.alive

    detector = SimGtDetector(SceneTruth(scene_dir), NOISE)
    pipeline = TrackingPipeline(detector, tracker, config)
    direct = list(pipeline.run(Frames(taken)))

    def summary(tracks):
        return [(t.track_id, t.box, t.confident, t.score) for t in tracks]

    assert len(results) == len(direct) == len(taken) and all(r.frame is f for r, f in zip(results, taken))
    assert [summary(r.tracks) for r in results] == [summary(d.tracks) for d in direct]
    assert any(t.confident for t in direct[-1].tracks)
    full_scans = [any(w.kind is WindowKind.FULL for w in d.windows) for d in direct]
    assert full_scans == [n % 4 == 1 for n in range(1, len(taken) + 1)]
