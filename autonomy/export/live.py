"""Live publishing during a mission: CoT over UDP and EarthRanger observations through the file queue.

Both are off unless ``export.cot.live`` / ``export.earthranger.live`` are set.
EarthRanger observations are queued on disk first and uploaded by a
background thread whenever the site answers, so a mission without a link
loses nothing: the queue is sent on a later run or by ``wildlive export``.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Iterable
from datetime import datetime, timedelta
from typing import TYPE_CHECKING

from autonomy.export.cot import CotPublisher
from autonomy.export.earthranger import observation
from autonomy.export.queue import FileQueue, QueueBusyError
from autonomy.export.uploader import EarthRangerUploader
from autonomy.types import GeoTrack

if TYPE_CHECKING:
    from autonomy.config import AppConfig

log = logging.getLogger(__name__)


class LiveExporter:
    """Call :meth:`publish` with each frame's geotracks; :meth:`close` at the end of the mission."""

    def __init__(self, config: AppConfig, run_id: str, time_origin: datetime) -> None:
        self._run_id = run_id
        self._time_origin = time_origin
        self._er = config.export.earthranger
        self._cot = (
            CotPublisher(config.export.cot, config.outputs.geoid_separation_m, run_id)
            if config.export.cot.live
            else None
        )
        self._queue = FileQueue(self._er.queue_dir) if self._er.live else None
        self._last_queued: dict[int, float] = {}
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        if self._queue is not None and self._er.url:
            self._thread = threading.Thread(target=self._upload_loop, name="earthranger-upload", daemon=True)
            self._thread.start()

    def publish(self, time_s: float, frame: int, geotracks: Iterable[GeoTrack]) -> None:
        tracks = [t for t in geotracks if t.confident]
        observed_at = self._time_origin + timedelta(seconds=time_s)
        if self._cot is not None:
            self._cot.publish(tracks, observed_at)
        if self._queue is None:
            return
        due = []
        for track in tracks:
            last = self._last_queued.get(track.track_id)
            if last is None or time_s - last >= self._er.live_interval_s:
                self._last_queued[track.track_id] = time_s
                due.append(observation(self._run_id, track, observed_at, frame))
        if due:
            self._queue.enqueue(due, self._er.batch_size)
            self._wake.set()

    def _upload_loop(self) -> None:
        try:
            uploader = EarthRangerUploader(self._er, self._queue)
        except (OSError, ValueError) as exc:
            log.error("live EarthRanger upload disabled: %s", exc)
            return
        while not self._stop.is_set():
            try:
                uploader.drain(stop=self._stop)
            except QueueBusyError as exc:
                log.warning("%s; live upload waits", exc)
            except Exception:
                # A background thread that dies stops uploads unnoticed: log loudly and try again later.
                log.exception("live EarthRanger upload failed")
            self._wake.wait(self._er.retry_max_s)
            self._wake.clear()

    def close(self) -> None:
        """Stop publishing; waits at most one request timeout for an upload in flight (the queue keeps the rest)."""
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(self._er.timeout_s + 1.0)
        if self._cot is not None:
            self._cot.close()
