"""Frame sources: video files (PyAV), folders of images, cameras and RTSP streams (OpenCV).

Every source yields ``(index, timestamp_s, frame)`` with a 1-based frame index
and a BGR uint8 frame. A frame that fails to decode mid-stream is skipped
with a warning and counted in ``decode_errors``; its index is not reused, so
indices stay aligned with ground truth.

``planar()`` yields the same frames as :class:`PlanarFrame` instead: for
yuv420p video the grey image is the decoder's Y plane, with no colour
conversion, and BGR is made only for the regions asked for (the detection
windows). A full-frame BGR conversion costs about as much as decoding at 4K.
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
_PLANAR_FORMATS = ("yuv420p",)


class PlanarFrame:
    """A decoded frame: its grey image at no cost, BGR converted only for the regions asked for.

    Build one with :meth:`from_yuv420` (a decoder's Y, U, V planes) or :meth:`from_bgr`.
    """

    def __init__(self, gray: np.ndarray, chroma: tuple[np.ndarray, np.ndarray] | None, bgr: np.ndarray | None) -> None:
        self.gray = gray
        self._chroma = chroma
        self._bgr = bgr

    @classmethod
    def from_yuv420(cls, y: np.ndarray, u: np.ndarray, v: np.ndarray) -> "PlanarFrame":
        """From (H, W) luma and (H/2, W/2) chroma planes of limited-range BT.601 yuv420p; H and W even."""
        height, width = y.shape
        if height % 2 or width % 2 or u.shape != (height // 2, width // 2) or v.shape != u.shape:
            raise ValueError(f"yuv420p planes must be HxW (even) and H/2xW/2, got {y.shape}, {u.shape}, {v.shape}")
        return cls(y, (u, v), None)

    @classmethod
    def from_bgr(cls, bgr: np.ndarray) -> "PlanarFrame":
        return cls(cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY), None, bgr)

    @property
    def is_bgr(self) -> bool:
        """Whether the frame is held in BGR already (so bgr() is free)."""
        return self._bgr is not None

    @property
    def width(self) -> int:
        return self.gray.shape[1]

    @property
    def height(self) -> int:
        return self.gray.shape[0]

    def bgr_region(self, x0: int, y0: int, x1: int, y1: int, out: np.ndarray | None = None) -> np.ndarray:
        """BGR pixels [y0, y1) x [x0, x1), written into ``out`` (same shape) when given.

        For yuv420p the region is widened to even bounds internally, as chroma is shared by 2x2 pixels.
        """
        x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, self.width), min(y1, self.height)
        if x1 <= x0 or y1 <= y0:
            raise ValueError(
                f"region ({x0}, {y0})-({x1}, {y1}) is empty or outside the {self.width}x{self.height} frame"
            )
        if self._bgr is not None:
            region = self._bgr[y0:y1, x0:x1]
        else:
            ex0, ey0 = x0 // 2 * 2, y0 // 2 * 2
            ex1, ey1 = min((x1 + 1) // 2 * 2, self.width), min((y1 + 1) // 2 * 2, self.height)
            region = _i420_to_bgr(self.gray, *self._chroma, ex0, ey0, ex1, ey1)[
                y0 - ey0 : y1 - ey0, x0 - ex0 : x1 - ex0
            ]
        if out is None:
            return np.ascontiguousarray(region)
        out[...] = region
        return out

    def bgr(self) -> np.ndarray:
        """The whole frame in BGR."""
        return self.bgr_region(0, 0, self.width, self.height)


def _i420_to_bgr(y, u, v, x0: int, y0: int, x1: int, y1: int) -> np.ndarray:
    """OpenCV's I420 layout for one even-bounded region: Y rows, then U and V each packed into rows of width w."""
    h, w = y1 - y0, x1 - x0
    packed = np.empty((h * 3 // 2, w), np.uint8)
    packed[:h] = y[y0:y1, x0:x1]
    chroma = packed[h:].reshape(-1)
    quarter = (h // 2) * (w // 2)
    chroma[:quarter] = u[y0 // 2 : y1 // 2, x0 // 2 : x1 // 2].reshape(-1)
    chroma[quarter:] = v[y0 // 2 : y1 // 2, x0 // 2 : x1 // 2].reshape(-1)
    return cv2.cvtColor(packed, cv2.COLOR_YUV2BGR_I420)


def _plane(frame: av.VideoFrame, index: int, height: int, width: int) -> np.ndarray:
    plane = frame.planes[index]
    return np.frombuffer(plane, np.uint8).reshape(height, plane.line_size)[:, :width]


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

    def planar(self) -> Iterator[tuple[int, float, PlanarFrame]]:
        """The frames as :class:`PlanarFrame` (grey without conversion where the source allows)."""
        for index, seconds, frame in self:
            yield index, seconds, PlanarFrame.from_bgr(frame)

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
    """An mp4/mov/mkv file decoded with PyAV; ``threads`` sets the decoder's frame threads (None: PyAV's default)."""

    def __init__(self, path: Path | str, threads: int | None = None) -> None:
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
        if threads is not None:
            if threads < 1:
                raise ValueError(f"decoder threads must be >= 1, got {threads}")
            self._stream.codec_context.thread_type = "AUTO"
            self._stream.codec_context.thread_count = threads
        rate = self._stream.average_rate or self._stream.guessed_rate
        self.fps = float(rate) if rate else 30.0
        self.frame_count = int(self._stream.frames) or None

    def __iter__(self) -> Iterator[Frame]:
        for index, seconds, decoded in self._decoded():
            yield index, seconds, decoded.to_ndarray(format="bgr24")

    def planar(self) -> Iterator[tuple[int, float, PlanarFrame]]:
        for index, seconds, decoded in self._decoded():
            if decoded.format.name in _PLANAR_FORMATS and decoded.width % 2 == 0 and decoded.height % 2 == 0:
                height, width = decoded.height, decoded.width
                yield (
                    index,
                    seconds,
                    PlanarFrame.from_yuv420(
                        _plane(decoded, 0, height, width),
                        _plane(decoded, 1, height // 2, width // 2),
                        _plane(decoded, 2, height // 2, width // 2),
                    ),
                )
            else:
                yield index, seconds, PlanarFrame.from_bgr(decoded.to_ndarray(format="bgr24"))

    def _decoded(self) -> Iterator[tuple[int, float, av.VideoFrame]]:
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
                yield index, seconds, decoded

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


def open_source(source: str | Path, decoder_threads: int | None = None) -> FrameSource:
    """The frame source for a video path, a folder, a camera index or a stream URL.

    ``decoder_threads`` applies to video files (PyAV's default when None).
    """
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
        return VideoFileSource(path, decoder_threads)
    raise SourceError(f"{path}: not a video ({', '.join(VIDEO_SUFFIXES)}), folder, camera index or stream URL")


class VideoWriter:
    """Writes BGR frames to an H.264 mp4 with PyAV; sizes are rounded down to even numbers.

    ``preset`` is x264's: ``ultrafast`` encodes an HD frame of savanna texture about three times faster than
    ``veryfast`` (37 against 114 ms on one core here) for a file half as large again, what a video written
    beside a live flight or for review wants.
    """

    def __init__(self, path: Path | str, fps: float, preset: str = "veryfast") -> None:
        self.path = Path(path)
        self.fps = fps
        self.preset = preset
        self._container = av.open(str(self.path), mode="w")
        self._stream = None
        self.frames = 0

    def write(self, frame: np.ndarray) -> None:
        height, width = frame.shape[0] // 2 * 2, frame.shape[1] // 2 * 2
        if self._stream is None:
            self._stream = self._container.add_stream("libx264", rate=Fraction(self.fps).limit_denominator(1001))
            self._stream.width, self._stream.height = width, height
            self._stream.pix_fmt = "yuv420p"
            self._stream.options = {"preset": self.preset, "crf": "23"}
        image = np.ascontiguousarray(frame[: self._stream.height, : self._stream.width])
        for packet in self._stream.encode(av.VideoFrame.from_ndarray(image, format="bgr24")):
            self._container.mux(packet)
        self.frames += 1

    def close(self) -> None:
        if self._stream is not None:
            for packet in self._stream.encode():
                self._container.mux(packet)
        self._container.close()
