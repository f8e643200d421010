"""Render a scenario to disk: video or frames, plus exact ground truth beside it.

Layout of the output folder (the contract later tools read):

* ``video.mp4`` (H.264, yuv420p, the camera's frame rate) or ``frames/000001.png``...
* ``gt/gt.txt``: MOT rows ``frame,id,x,y,w,h,1,class,visibility`` (frames from 1)
* ``masks/000001.png``: uint16 instance id maps (0 = ground)
* ``animals.csv``: every animal on every frame, geodetic and local
* ``telemetry.jsonl``: vehicle, gimbal and camera per frame
* ``scenario.yaml``: the resolved scenario (seed, resolution and length applied)
"""

from __future__ import annotations

import json
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Literal

import av
import cv2
import numpy as np

from perception.camera import CameraConfig
from perception.configuration import validate_mapping
from sim.scenario import Scenario
from sim.world.geometry import GeodeticFrame
from sim.world.renderer import RenderedFrame
from sim.world.trajectory import TrajectorySample, sample_trajectory
from sim.world.world import World

RESOLUTIONS = {"4k": (3840, 2160), "hd": (1920, 1080)}
_BITRATE_4K_BPS = 52_000_000  # a DJI-class 4K30 stream; scaled by pixel count for other sizes
_MIN_BITRATE_BPS = 4_000_000
_PNG_FAST = [cv2.IMWRITE_PNG_COMPRESSION, 1, cv2.IMWRITE_PNG_STRATEGY, cv2.IMWRITE_PNG_STRATEGY_RLE]


@dataclass(frozen=True)
class RenderSummary:
    out_dir: Path
    frames: int
    width: int
    height: int
    fps: float
    animals: int
    gt_rows: int
    seconds: float
    files: tuple[str, ...]
    drawn_as: dict[str, int]  # GT boxes by how the animal was drawn: real cut-out or top-down sprite

    @property
    def render_fps(self) -> float:
        return self.frames / self.seconds if self.seconds > 0 else float("inf")


def bitrate_for(camera: CameraConfig) -> int:
    pixels = camera.width * camera.height
    return max(_MIN_BITRATE_BPS, round(_BITRATE_4K_BPS * pixels / (3840 * 2160)))


def resolve_scenario(
    scenario: Scenario, resolution: str | None = None, frames: int | None = None, seed: int | None = None
) -> Scenario:
    """The scenario with command-line overrides applied (what ``scenario.yaml`` records)."""
    camera = scenario.camera
    if resolution is not None:
        if resolution not in RESOLUTIONS:
            raise ValueError(f"resolution must be one of {', '.join(RESOLUTIONS)}, got {resolution!r}")
        camera = camera.scaled(*RESOLUTIONS[resolution])
    data = scenario.model_dump()
    data["camera"] = camera.model_dump()
    if seed is not None:
        data["seed"] = seed
    if frames is not None:
        if frames < 1:
            raise ValueError(f"frames must be at least 1, got {frames}")
        data["duration_s"] = frames / camera.fps
    return validate_mapping(data, Scenario, f"scenario {scenario.name!r} with overrides")


class _MediaWriter:
    """Encodes video (or colour PNGs) and mask PNGs on two background threads."""

    def __init__(self, out_dir: Path, camera: CameraConfig, fmt: Literal["video", "frames"]):
        self._fmt = fmt
        self._out = out_dir
        self._error: BaseException | None = None
        self._container = None
        if fmt == "video":
            self._container = av.open(str(out_dir / "video.mp4"), mode="w")
            stream = self._container.add_stream("libx264", rate=Fraction(camera.fps).limit_denominator(1001))
            stream.width, stream.height = camera.width, camera.height
            stream.pix_fmt = "yuv420p"
            stream.bit_rate = bitrate_for(camera)
            # Constant bitrate, as drone cameras record: x264 pads easy (hovering) scenes up to it. One encoder
            # thread: x264's frame threads share the bitrate budget as they finish, so two renders of one
            # scenario decoded to different pixels, and a small animal's track with them.
            rate = str(stream.bit_rate)
            stream.options = {
                "preset": "veryfast",
                "minrate": rate,
                "maxrate": rate,
                "bufsize": str(stream.bit_rate // 2),
                "x264-params": "nal-hrd=cbr",
                "threads": "1",
            }
            self._stream = stream
        else:
            (out_dir / "frames").mkdir(exist_ok=True)
        self._queues = {"image": queue.Queue(maxsize=3), "mask": queue.Queue(maxsize=3)}
        self._threads = [
            threading.Thread(target=self._run, args=(self._queues["image"], self._write_image), daemon=True),
            threading.Thread(target=self._run, args=(self._queues["mask"], self._write_mask), daemon=True),
        ]
        for thread in self._threads:
            thread.start()

    def put(self, index: int, frame: RenderedFrame) -> None:
        if self._error is not None:
            raise RuntimeError(f"writing frame output failed: {self._error}") from self._error
        self._queues["image"].put((index, frame.image))
        self._queues["mask"].put((index, frame.id_map))

    def _run(self, jobs: queue.Queue, write) -> None:
        while (item := jobs.get()) is not None:
            try:
                write(*item)
            except BaseException as exc:  # reported to the rendering thread on its next put
                self._error = exc

    def _write_image(self, index: int, image: np.ndarray) -> None:
        if self._fmt == "video":
            for packet in self._stream.encode(av.VideoFrame.from_ndarray(image, format="bgr24")):
                self._container.mux(packet)
        else:
            _write_png(self._out / "frames" / f"{index:06d}.png", image)

    def _write_mask(self, index: int, id_map: np.ndarray) -> None:
        _write_png(self._out / "masks" / f"{index:06d}.png", id_map)

    def close(self) -> None:
        for jobs in self._queues.values():
            jobs.put(None)
        for thread in self._threads:
            thread.join()
        if self._container is not None:
            if self._error is None:
                for packet in self._stream.encode(None):
                    self._container.mux(packet)
            self._container.close()
        if self._error is not None:
            raise RuntimeError(f"writing frame output failed: {self._error}") from self._error


def _write_png(path: Path, image: np.ndarray) -> None:
    ok, data = cv2.imencode(".png", image, _PNG_FAST)
    if not ok:
        raise OSError(f"{path}: PNG encoding failed")
    path.write_bytes(data.tobytes())


def telemetry_record(
    frame_number: int, time_s: float, sample: TrajectorySample, camera: CameraConfig, geo: GeodeticFrame
) -> dict:
    pose = sample.pose
    lat, lon, alt = geo.to_geodetic(pose.east_m, pose.north_m, pose.up_m)
    k = camera.matrix
    return {
        "frame": frame_number,
        "time_s": round(time_s, 6),
        "lat": round(float(lat), 9),
        "lon": round(float(lon), 9),
        "alt_amsl_m": round(float(alt), 4),
        "alt_rel_m": round(pose.up_m, 4),
        "roll_deg": round(pose.roll_deg, 4),
        "pitch_deg": round(pose.pitch_deg, 4),
        "yaw_deg": round(pose.yaw_deg % 360.0, 4),
        "gimbal_roll_deg": round(pose.gimbal_roll_deg, 4),
        "gimbal_pitch_deg": round(pose.gimbal_pitch_deg, 4),
        "gimbal_yaw_deg": round(pose.gimbal_yaw_deg % 360.0, 4),
        "gimbal_frame": pose.gimbal_frame,
        "camera": {
            "width": camera.width,
            "height": camera.height,
            "fx": round(float(k[0, 0]), 6),
            "fy": round(float(k[1, 1]), 6),
            "cx": round(float(k[0, 2]), 6),
            "cy": round(float(k[1, 2]), 6),
            "hfov_deg": camera.hfov_deg,
            "distortion": list(camera.distortion),
        },
    }


def _remove_previous_media(out: Path) -> None:
    """Delete what an earlier render into ``out`` left, so no stale frame outlives this one."""
    stale = [
        out / "video.mp4",
        *(out / "masks").glob("[0-9]" * 6 + ".png"),
        *(out / "frames").glob("[0-9]" * 6 + ".png"),
    ]
    for path in stale:
        path.unlink(missing_ok=True)


def render_sequence(
    scenario: Scenario,
    out_dir: Path | str,
    fmt: Literal["video", "frames"] = "video",
    progress: Callable[[int], None] | None = None,
) -> RenderSummary:
    """Render the (resolved) ``scenario`` into ``out_dir``; see the module docstring for the layout.

    ``progress``, when given, is called with the number of frames written after each one.
    """
    if fmt not in ("video", "frames"):
        raise ValueError(f"format must be 'video' or 'frames', got {fmt!r}")
    out = Path(out_dir)
    (out / "gt").mkdir(parents=True, exist_ok=True)
    (out / "masks").mkdir(exist_ok=True)
    _remove_previous_media(out)
    (out / "scenario.yaml").write_text(scenario.to_yaml())
    started = time.perf_counter()
    camera = scenario.camera
    world = World.from_scenario(scenario)
    total = scenario.frame_count
    dt = 1.0 / camera.fps
    writer = _MediaWriter(out, camera, fmt)
    gt_rows = 0
    drawn_as = {"cutout": 0, "sprite": 0}
    try:
        with (
            open(out / "gt" / "gt.txt", "w", newline="\n") as gt,
            open(out / "animals.csv", "w", newline="\n") as animals_csv,
            open(out / "telemetry.jsonl", "w", newline="\n") as telemetry,
        ):
            animals_csv.write("frame,time_s,animal_id,species,lat,lon,alt_amsl_m,east_m,north_m,heading_deg,in_view\n")
            for number in range(1, total + 1):
                time_s = (number - 1) * dt
                sample = sample_trajectory(scenario.trajectory, time_s, scenario.origin)
                rendered = world.render(sample.pose, camera)
                writer.put(number, rendered)
                visible = {box.animal_id for box in rendered.boxes}
                for box in rendered.boxes:
                    gt.write(
                        f"{number},{box.animal_id},{box.x},{box.y},{box.w},{box.h},1,{box.coco_class},{box.visibility:.4f}\n"
                    )
                gt_rows += len(rendered.boxes)
                for kind, count in rendered.appearance_counts.items():
                    drawn_as[kind] += count
                for a in world.animals:
                    animals_csv.write(
                        f"{number},{time_s:.6f},{a.animal_id},{a.species},{a.lat_deg:.9f},{a.lon_deg:.9f},"
                        f"{a.alt_amsl_m:.4f},{a.east_m:.4f},{a.north_m:.4f},{a.heading_deg % 360.0:.3f},"
                        f"{int(a.animal_id in visible)}\n"
                    )
                telemetry.write(json.dumps(telemetry_record(number, time_s, sample, camera, world.frame)) + "\n")
                world.step(dt)
                if progress is not None:
                    progress(number)
    finally:
        writer.close()
    files = sorted(str(p.relative_to(out)) for p in out.iterdir())
    return RenderSummary(
        out,
        total,
        camera.width,
        camera.height,
        camera.fps,
        len(world.animals),
        gt_rows,
        time.perf_counter() - started,
        tuple(files),
        drawn_as,
    )
