"""Frame sources: video files (PyAV), folders of images, cameras and RTSP streams (OpenCV).

Every source yields ``(index, timestamp_s, frame)`` with a 1-based frame index
and a BGR uint8 frame. A frame that fails to decode mid-stream is skipped
with a warning and counted in ``decode_errors``; its index is not reused, so
indices stay aligned with ground truth.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Iterator
from fractions import Fraction
from pathlib import Path

import av
import cv2
import numpy as np

log = logging.getLogger(__name__)

VIDEO_SUFFIXES = (".mp4", ".mov", ".mkv", ".avi", ".m4v")
IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff")
Frame = tuple[int, float, np.ndarray]


class SourceError(ValueError):
    """A frame source cannot be opened; the message names it."""


class FrameSource:
    """Base class: iterate for frames; ``decode_errors`` counts skipped frames."""

    name: str
    fps: float
    frame_count: int | None

    def __init__(self) -> None:
        self.decode_errors = 0

    def __iter__(self) -> Iterator[Frame]:
        raise NotImplementedError

    def close(self) -> None:
        """Release the underlying file or device."""

    def __enter__(self) -> "FrameSource":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _skip(self, index: int, reason: str) -> None:
        self.decode_errors += 1
        log.warning("%s: frame %d could not be decoded (%s); skipped", self.name, index, reason)


class VideoFileSource(FrameSource):
    """An mp4/mov/mkv file decoded with PyAV."""

    def __init__(self, path: Path | str) -> None:
        super().__init__()
        self.path = Path(path)
        self.name = str(self.path)
        try:
            self._container = av.open(str(self.path))
        except (av.error.FFmpegError, OSError) as exc:
            raise SourceError(f"{self.path}: cannot open video: {exc}") from None
        if not self._container.streams.video:
            self._container.close()
            raise SourceError(f"{self.path}: no video stream")
        self._stream = self._container.streams.video[0]
        rate = self._stream.average_rate or self._stream.guessed_rate
        self.fps = float(rate) if rate else 30.0
        self.frame_count = int(self._stream.frames) or None

    def __iter__(self) -> Iterator[Frame]:
        stream = self._stream
        counter = 0
        start_pts = None
        for packet in self._container.demux(stream):
            try:
                frames = packet.decode()
            except av.error.FFmpegError as exc:
                counter += 1
                self._skip(counter, str(exc))
                continue
            for decoded in frames:
                if decoded.pts is not None and stream.time_base is not None:
                    if start_pts is None:
                        start_pts = decoded.pts
                    seconds = float((decoded.pts - start_pts) * stream.time_base)
                    index = max(counter + 1, int(round(seconds * self.fps)) + 1)
                else:
                    index = counter + 1
                    seconds = (index - 1) / self.fps
                counter = index
                yield index, seconds, decoded.to_ndarray(format="bgr24")

    def close(self) -> None:
        self._container.close()


def _natural_key(path: Path) -> list:
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", path.name)]


class FolderSource(FrameSource):
    """A folder of images, in name order (numbers compared as numbers)."""

    def __init__(self, path: Path | str, fps: float = 30.0) -> None:
        super().__init__()
        self.path = Path(path)
        self.name = str(self.path)
        self.fps = fps
        self.files = sorted(
            (p for p in self.path.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES and p.is_file()), key=_natural_key
        )
        if not self.files:
            raise SourceError(f"{self.path}: no image files ({', '.join(IMAGE_SUFFIXES)})")
        self.frame_count = len(self.files)

    def __iter__(self) -> Iterator[Frame]:
        for index, path in enumerate(self.files, start=1):
            frame = cv2.imread(str(path), cv2.IMREAD_COLOR)
            if frame is None:
                self._skip(index, f"{path.name} is not a readable image")
                continue
            yield index, (index - 1) / self.fps, frame


class CaptureSource(FrameSource):
    """A camera index or stream URL (RTSP, HTTP) read with OpenCV."""

    def __init__(self, target: int | str, max_failures: int = 30) -> None:
        super().__init__()
        self.name = str(target)
        self.max_failures = max_failures
        self._capture = cv2.VideoCapture(target)
        if not self._capture.isOpened():
            raise SourceError(f"{target}: cannot open camera or stream")
        fps = self._capture.get(cv2.CAP_PROP_FPS)
        self.fps = float(fps) if fps and fps > 0 else 30.0
        self.frame_count = None

    def __iter__(self) -> Iterator[Frame]:
        index = 0
        failed: list[int] = []
        # A live stream drops frames: failed reads count as decode errors once a later read succeeds;
        # many in a row mean the stream ended.
        while len(failed) < self.max_failures:
            index += 1
            ok, frame = self._capture.read()
            if not ok or frame is None:
                failed.append(index)
                continue
            for lost in failed:
                self._skip(lost, "read failed")
            failed = []
            millis = self._capture.get(cv2.CAP_PROP_POS_MSEC)
            yield index, (millis / 1000.0 if millis and millis > 0 else (index - 1) / self.fps), frame

    def close(self) -> None:
        self._capture.release()


def open_source(source: str | Path) -> FrameSource:
    """The frame source for a video path, a folder, a camera index or a stream URL."""
    text = str(source)
    if text.isdigit():
        return CaptureSource(int(text))
    if "://" in text:
        return CaptureSource(text)
    path = Path(text)
    if path.is_dir():
        return FolderSource(path)
    if not path.exists():
        raise SourceError(f"{path}: no such file or folder")
    if path.suffix.lower() in VIDEO_SUFFIXES:
        return VideoFileSource(path)
    raise SourceError(f"{path}: not a video ({', '.join(VIDEO_SUFFIXES)}), folder, camera index or stream URL")


class VideoWriter:
    """Writes BGR frames to an H.264 mp4 with PyAV; sizes are rounded down to even numbers."""

    def __init__(self, path: Path | str, fps: float) -> None:
        self.path = Path(path)
        self.fps = fps
        self._container = av.open(str(self.path), mode="w")
        self._stream = None
        self.frames = 0

    def write(self, frame: np.ndarray) -> None:
        height, width = frame.shape[0] // 2 * 2, frame.shape[1] // 2 * 2
        if self._stream is None:
            self._stream = self._container.add_stream("libx264", rate=Fraction(self.fps).limit_denominator(1001))
            self._stream.width, self._stream.height = width, height
            self._stream.pix_fmt = "yuv420p"
            self._stream.options = {"preset": "veryfast", "crf": "23"}
        image = np.ascontiguousarray(frame[: self._stream.height, : self._stream.width])
        for packet in self._stream.encode(av.VideoFrame.from_ndarray(image, format="bgr24")):
            self._container.mux(packet)
        self.frames += 1

    def close(self) -> None:
        if self._stream is not None:
            for packet in self._stream.encode():
                self._container.mux(packet)
        self._container.close()
