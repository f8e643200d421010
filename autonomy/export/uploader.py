"""Sends the file queue to EarthRanger, in order, when a link is available.

Delivery: a batch leaves the queue only after a 2xx answer, and the durable
cursor is advanced before the batch file is deleted, so nothing is lost and
no acknowledged batch is ever sent again, across restarts and outages. The
one case a client alone cannot decide is a request the server processed whose
answer never arrived (link cut or crash in between): that batch is resent
with the same ``Idempotency-Key`` header (its batch id) and the same
observations, whose ``manufacturer_id`` + ``recorded_at`` identify each one,
so the server can recognise the repeat.

The bearer token goes to the configured site and nowhere else: redirects are
never followed (urllib would resend the Authorization header to the new host,
as a GET whose 200 would look like a delivery), so a 3xx leaves the batch
queued. The token file must be owner-only, and the token never appears in an
error or a log line, even where the server echoes it back.
"""

from __future__ import annotations

import http.client
import json
import logging
import re
import threading
import time
import urllib.error
import urllib.request
from dataclasses import dataclass

from autonomy.export.config import EarthRangerConfig
from autonomy.export.earthranger import status_url
from autonomy.export.queue import FileQueue, QueuedBatch
from autonomy.secret_files import read_owner_only

log = logging.getLogger(__name__)

# Answers that say the payload itself is wrong: resending it can never succeed.
_PERMANENT_STATUSES = frozenset({400, 413, 422})
# The server already holds this batch (idempotent replay).
_DUPLICATE_STATUSES = frozenset({409})
# RFC 6750 b64token: all a bearer token may hold, so it can neither end the header line nor add one.
_BEARER_TOKEN = re.compile(rb"[A-Za-z0-9._~+/-]+=*")
_REDACTED = "[token]"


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
    """The bearer token in ``path`` (None without a path); errors name the file, never what it holds."""
    if not path:
        return None
    token = read_owner_only(path, "EarthRanger token file").strip()
    if not token:
        raise ValueError(f"{path}: the EarthRanger token file is empty")
    if not _BEARER_TOKEN.fullmatch(token):
        raise ValueError(
            f"{path}: the EarthRanger token file must hold one bearer token (letters, digits and -._~+/=), nothing else"
        )
    return token.decode("ascii")


class _RefuseRedirects(urllib.request.HTTPRedirectHandler):
    """Turns every 3xx into an :class:`urllib.error.HTTPError` instead of a request to the new address."""

    def redirect_request(self, req, fp, code, msg, headers, newurl):
        return None


class EarthRangerUploader:
    def __init__(self, config: EarthRangerConfig, queue: FileQueue, url: str | None = None) -> None:
        self._config = config
        self._queue = queue
        self.endpoint = status_url(config, url)
        self._token = read_token(config.token_file)
        self._opener = urllib.request.build_opener(_RefuseRedirects)

    def _redacted(self, text: str) -> str:
        return text.replace(self._token, _REDACTED) if self._token else text

    def send(self, batch: QueuedBatch) -> None:
        body = json.dumps(list(batch.observations), separators=(",", ":")).encode("utf-8")
        headers = {"Content-Type": "application/json", "Idempotency-Key": batch.batch_id}
        if self._token:
            headers["Authorization"] = f"Bearer {self._token}"
        request = urllib.request.Request(self.endpoint, data=body, headers=headers, method="POST")
        try:
            with self._opener.open(request, timeout=self._config.timeout_s) as response:
                response.read()
        except urllib.error.HTTPError as exc:
            exc.close()
            if exc.code in _DUPLICATE_STATUSES:
                return
            detail = f"HTTP {exc.code} {exc.reason} for batch {batch.batch_id}"
            if 300 <= exc.code < 400:
                detail += f": redirect to {exc.headers.get('Location')!r} not followed; set the site's own URL"
            if exc.code in _PERMANENT_STATUSES:
                raise PermanentUploadError(self._redacted(detail)) from None
            raise TransientUploadError(self._redacted(detail)) from None
        except (urllib.error.URLError, OSError, http.client.HTTPException) as exc:
            reason = getattr(exc, "reason", exc)
            raise TransientUploadError(self._redacted(f"{self.endpoint}: {reason}")) from None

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
