"""Sends the file queue to EarthRanger, in order, when a link is available.

Delivery: a batch leaves the queue only after a 2xx answer, and the durable
cursor is advanced before the batch file is deleted, so nothing is lost and
no acknowledged batch is ever sent again, across restarts and outages. The
one case a client alone cannot decide is a request the server processed whose
answer never arrived (link cut or crash in between): that batch is resent
with the same ``Idempotency-Key`` header (its batch id) and the same
observations, whose ``manufacturer_id`` + ``recorded_at`` identify each one,
so the server can recognise the repeat.
"""

from __future__ import annotations

import json
import logging
import threading
import time
import urllib.error
import urllib.request
from dataclasses import dataclass
from pathlib import Path

from autonomy.export.config import EarthRangerConfig
from autonomy.export.earthranger import status_url
from autonomy.export.queue import FileQueue, QueuedBatch

log = logging.getLogger(__name__)

# Answers that say the payload itself is wrong: resending it can never succeed.
_PERMANENT_STATUSES = frozenset({400, 413, 422})
# The server already holds this batch (idempotent replay).
_DUPLICATE_STATUSES = frozenset({409})


class TransientUploadError(Exception):
    """The server could not be reached or failed; the batch stays queued."""


class PermanentUploadError(Exception):
    """The server refused the batch's content; it is set aside."""


@dataclass(frozen=True)
class DrainReport:
    sent_batches: int
    sent_observations: int
    rejected_batches: int
    pending_batches: int
    failed_attempts: int
    last_error: str | None


def read_token(path: str) -> str | None:
    if not path:
        return None
    token = Path(path).read_text(encoding="utf-8").strip()
    if not token:
        raise ValueError(f"{path}: the EarthRanger token file is empty")
    return token


class EarthRangerUploader:
    def __init__(self, config: EarthRangerConfig, queue: FileQueue, url: str | None = None) -> None:
        self._config = config
        self._queue = queue
        self.endpoint = status_url(config, url)
        self._token = read_token(config.token_file)

    def send(self, batch: QueuedBatch) -> None:
        body = json.dumps(list(batch.observations), separators=(",", ":")).encode("utf-8")
        headers = {"Content-Type": "application/json", "Idempotency-Key": batch.batch_id}
        if self._token:
            headers["Authorization"] = f"Bearer {self._token}"
        request = urllib.request.Request(self.endpoint, data=body, headers=headers, method="POST")
        try:
            with urllib.request.urlopen(request, timeout=self._config.timeout_s) as response:
                response.read()
        except urllib.error.HTTPError as exc:
            if exc.code in _DUPLICATE_STATUSES:
                return
            detail = f"HTTP {exc.code} {exc.reason} for batch {batch.batch_id}"
            if exc.code in _PERMANENT_STATUSES:
                raise PermanentUploadError(detail) from None
            raise TransientUploadError(detail) from None
        except (urllib.error.URLError, OSError) as exc:
            reason = getattr(exc, "reason", exc)
            raise TransientUploadError(f"{self.endpoint}: {reason}") from None

    def drain(self, stop: threading.Event | None = None, deadline_s: float | None = None) -> DrainReport:
        """Send every queued batch in order, retrying with exponential backoff on failures.

        Returns when the queue is empty, ``stop`` is set, or ``deadline_s``
        seconds have passed (then the rest stays queued for the next drain).
        """
        stop = stop or threading.Event()
        started = time.monotonic()
        sent = observations = rejected = failures = attempts_failed = 0
        last_error: str | None = None
        with self._queue.uploader_lock():
            while not stop.is_set():
                pending = self._queue.pending()
                if not pending:
                    break
                batch = pending[0]
                try:
                    self.send(batch)
                except PermanentUploadError as exc:
                    log.error("EarthRanger refused a batch, set aside in the queue's rejected/: %s", exc)
                    self._queue.reject(batch, str(exc))
                    rejected += 1
                    last_error = str(exc)
                    continue
                except TransientUploadError as exc:
                    last_error = str(exc)
                    delay = min(self._config.retry_initial_s * 2**failures, self._config.retry_max_s)
                    failures += 1
                    attempts_failed += 1
                    if deadline_s is not None:
                        remaining = deadline_s - (time.monotonic() - started)
                        if remaining <= 0:
                            break
                        delay = min(delay, remaining)
                    log.warning("EarthRanger upload failed (%s); retrying in %.1f s", exc, delay)
                    stop.wait(delay)
                    continue
                self._queue.ack(batch)
                sent += 1
                observations += len(batch.observations)
                failures = 0
        return DrainReport(sent, observations, rejected, len(self._queue.pending()), attempts_failed, last_error)
