"""Closed loop between the simulated vehicle and the synthetic world, and the truth it leaves behind.

* :class:`ClosedLoopCamera` renders the world at the vehicle's true pose and
  gimbal angles at a fixed rate, stamped as the vehicle publishes that pose.
  ``read()`` returns ``(index, capture_time_s, image)`` as the app's frame
  sources do; the world's animals advance by the vehicle's simulated time
  between frames, so both share one timeline.
* :class:`LiveGtDetector` is the ``sim-gt`` detector over :class:`CameraTruth`,
  the id maps of the frames just rendered, instead of a scene folder on disk.
* :class:`TruthRecorder` writes ``world/vehicle.jsonl`` at ``rate_hz``; the
  camera writes ``world/animals.csv`` (every animal at every rendered frame)
  and ``world/gt.txt`` (MOT ground-truth boxes, frames numbered as the camera
  numbers them). Times are on the clock given, the app's run clock.
"""

from __future__ import annotations

import csv
import json
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from pathlib import Path

import numpy as np

from perception.camera import CameraConfig
from perception.frames import VideoWriter
from sim.gt_detector import ZEBRA, SimGtConfig, SimGtDetector
from sim.vehicle import SimVehicle, VehicleTruth
from sim.world import CameraPose, World

ANIMALS_COLUMNS = ("time_s", "frame", "animal_id", "species", "lat", "lon", "alt")
_KEPT_ID_MAPS = 4  # frames rendered but not yet detected; the hand-off holds one, the worker one
_MIN_RENDER_AGL_M = 1.0
_FRESH_TRUTH_STEPS = 4  # vehicle steps a frame waits for the next one before taking the truth it has
_FRESH_TRUTH_POLL_S = 0.0005


def camera_pose(world: World, truth: VehicleTruth) -> CameraPose:
    """The camera pose of the vehicle's truth: earth-frame (stabilised) gimbal on the vehicle."""
    return CameraPose.from_geodetic(
        world.frame,
        truth.lat,
        truth.lon,
        truth.alt_amsl,
        roll_deg=truth.roll,
        pitch_deg=truth.pitch,
        yaw_deg=truth.yaw,
        gimbal_roll_deg=truth.gimbal_roll,
        gimbal_pitch_deg=truth.gimbal_pitch,
        gimbal_yaw_deg=truth.gimbal_yaw,
        gimbal_frame="earth",
    )


class ClosedLoopCamera:
    """Frames of ``world`` seen from ``vehicle`` at ``rate_hz``, with the world truth written to ``world_dir``."""

    def __init__(
        self,
        world: World,
        vehicle: SimVehicle,
        camera: CameraConfig,
        rate_hz: float,
        world_dir: Path | str,
        clock: Callable[[], float] = time.monotonic,
        video_path: Path | str | None = None,
    ) -> None:
        if not 0.1 <= rate_hz <= 60.0:
            raise ValueError(f"rate_hz must be within 0.1..60, got {rate_hz}")
        self.world = world
        self.vehicle = vehicle
        self.camera = camera
        self.period_s = 1.0 / rate_hz
        self.clock = clock
        self.world_dir = Path(world_dir)
        self.world_dir.mkdir(parents=True, exist_ok=True)
        self._animals_file = (self.world_dir / "animals.csv").open("w", newline="")
        self._animals = csv.writer(self._animals_file)
        self._animals.writerow(ANIMALS_COLUMNS)
        self._gt_file = (self.world_dir / "gt.txt").open("w")
        # What the camera saw, frame k of the video being camera frame k (gt.txt's numbering)
        self._video = VideoWriter(video_path, rate_hz, preset="ultrafast") if video_path is not None else None
        self._id_maps: OrderedDict[int, np.ndarray] = OrderedDict()
        self._lock = threading.Lock()
        self._index = 0
        self._next_due: float | None = None
        self._world_time_s: float | None = None
        self.render_s = 0.0
        self.appearance_counts: dict[str, int] = {}  # animals in view, frame by frame, by how they were drawn
        self._closed = False

    def read(self) -> tuple[int, float, np.ndarray] | None:
        """Wait for the next frame time, then render the world at the vehicle's pose now."""
        if self._closed:
            return None
        now = self.clock()
        self._next_due = now if self._next_due is None else max(self._next_due + self.period_s, now)
        if self._next_due > now:
            time.sleep(self._next_due - now)
        truth = self._fresh_truth()
        capture_s = self.clock()
        if self._world_time_s is not None and truth.time_s > self._world_time_s:
            self.world.step(truth.time_s - self._world_time_s)
        self._world_time_s = truth.time_s
        started = time.perf_counter()
        image, id_map, boxes = self._render(truth)
        self.render_s += time.perf_counter() - started
        self._index += 1
        self._record(self._index, capture_s, id_map, boxes)
        if self._video is not None:
            # close() runs on the app's thread at shutdown: a frame half-encoded as the encoder flushes crashes it.
            with self._lock:
                if not self._closed:
                    self._video.write(image)
        return self._index, capture_s, image

    def _fresh_truth(self) -> VehicleTruth:
        """The truth of the vehicle's next step, taken as it is published.

        The frame is stamped now, and the app looks its pose up at the stamp: the truth already there
        was published up to one step earlier (0-20 ms at 50 Hz, 0.6 degrees of a 60 deg/s gimbal slew).
        A vehicle that does not step within a few steps' time (stopped, or stalled) gives what it has.
        """
        current = self.vehicle.truth()
        deadline = time.monotonic() + _FRESH_TRUTH_STEPS * self.vehicle.step_s / self.vehicle.speedup
        while time.monotonic() < deadline:
            time.sleep(_FRESH_TRUTH_POLL_S)
            truth = self.vehicle.truth()
            if truth.time_s != current.time_s:
                return truth
        return self.vehicle.truth()

    def _render(self, truth: VehicleTruth):
        if truth.alt_agl < _MIN_RENDER_AGL_M:
            # On the ground the lens sees nothing useful (and the world has no ground clutter model): a dark frame.
            blank = np.zeros((self.camera.height, self.camera.width), np.uint16)
            return np.zeros((self.camera.height, self.camera.width, 3), np.uint8), blank, ()
        try:
            frame = self.world.render(camera_pose(self.world, truth), self.camera)
        except ValueError:
            # The camera sees the horizon (vehicle tilted or gimbal raised): render as overexposed sky.
            blank = np.zeros((self.camera.height, self.camera.width), np.uint16)
            return np.full((self.camera.height, self.camera.width, 3), 255, np.uint8), blank, ()
        for kind, count in frame.appearance_counts.items():
            self.appearance_counts[kind] = self.appearance_counts.get(kind, 0) + count
        return frame.image, frame.id_map, frame.boxes

    def warm_up(self) -> None:
        """Render once without recording: the first render synthesises the ground texture (seconds)."""
        self.world.render(CameraPose(0.0, 0.0, 50.0), self.camera)

    def _record(self, index: int, capture_s: float, id_map: np.ndarray, boxes) -> None:
        with self._lock:
            if self._closed:
                return
            self._id_maps[index] = id_map
            while len(self._id_maps) > _KEPT_ID_MAPS:
                self._id_maps.popitem(last=False)
            stamp = f"{capture_s:.3f}"
            for animal in self.world.animals:
                self._animals.writerow(
                    (
                        stamp,
                        index,
                        animal.animal_id,
                        animal.species,
                        f"{animal.lat_deg:.8f}",
                        f"{animal.lon_deg:.8f}",
                        f"{animal.alt_amsl_m:.3f}",
                    )
                )
            for box in boxes:
                self._gt_file.write(
                    f"{index},{box.animal_id},{box.x},{box.y},{box.w},{box.h},1,{box.coco_class},{box.visibility:.3f}\n"
                )
            self._animals_file.flush()
            self._gt_file.flush()

    def id_map(self, index: int) -> np.ndarray:
        with self._lock:
            if index not in self._id_maps:
                raise KeyError(f"frame {index} is no longer kept (only the last {_KEPT_ID_MAPS} are)")
            return self._id_maps[index]

    def coco_classes(self) -> dict[int, int]:
        return {animal.animal_id: animal.coco_class for animal in self.world.animals}

    def close(self) -> None:
        with self._lock:
            self._closed = True
            self._animals_file.close()
            self._gt_file.close()
            if self._video is not None:
                self._video.close()


class CameraTruth:
    """The closed loop's truth for ``sim-gt``: the id maps the camera rendered beside its frames."""

    name = "closed-loop"
    has_masks = True

    def __init__(self, camera: ClosedLoopCamera) -> None:
        self.camera = camera
        self.classes = camera.coco_classes()

    def id_map(self, index: int, shape: tuple[int, int]) -> np.ndarray:
        return self.camera.id_map(index)

    def class_id(self, index: int, animal_id: int) -> int:
        return self.classes.get(animal_id, ZEBRA)


class LiveGtDetector(SimGtDetector):
    """``sim-gt`` on the live closed loop: the same noise model over the camera's truth."""

    def __init__(self, camera: ClosedLoopCamera, config: SimGtConfig | None = None) -> None:
        super().__init__(CameraTruth(camera), config)


class TruthRecorder:
    """Writes the vehicle's true pose to ``path`` (JSON lines) at ``rate_hz`` from its own thread."""

    def __init__(
        self, vehicle: SimVehicle, path: Path | str, rate_hz: float = 20.0, clock: Callable[[], float] = time.monotonic
    ) -> None:
        if not 10.0 <= rate_hz <= 200.0:
            raise ValueError(f"rate_hz must be within 10..200, got {rate_hz}")
        self.vehicle = vehicle
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.period_s = 1.0 / rate_hz
        self.clock = clock
        self.samples = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> "TruthRecorder":
        self._thread = threading.Thread(target=self._run, name="truth-recorder", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)

    def _run(self) -> None:
        # The last sample is taken once stop() is called, so the record ends with the state the run left the
        # vehicle in (a hold commanded at shutdown lands between two ticks).
        with self.path.open("w") as out:
            next_tick = time.monotonic()
            stopping = False
            while not stopping:
                stopping = self._stop.is_set()
                truth = self.vehicle.truth()
                record = {
                    "time_s": round(self.clock(), 4),
                    "lat": truth.lat,
                    "lon": truth.lon,
                    "alt_amsl": round(truth.alt_amsl, 3),
                    "alt_agl": round(truth.alt_agl, 3),
                    "roll": round(truth.roll, 3),
                    "pitch": round(truth.pitch, 3),
                    "yaw": round(truth.yaw, 3),
                    "gimbal_pitch": round(truth.gimbal_pitch, 3),
                    "gimbal_yaw": round(truth.gimbal_yaw, 3),
                    "mode": truth.mode,
                    "armed": truth.armed,
                }
                out.write(json.dumps(record) + "\n")
                out.flush()
                self.samples += 1
                next_tick += self.period_s
                self._stop.wait(max(next_tick - time.monotonic(), 0.0))
