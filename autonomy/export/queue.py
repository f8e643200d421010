"""A durable, ordered file queue of observation batches.

Layout of the queue folder::

    queue.json           the queue's random id (prefix of every batch id)
    cursor.json          {"acked_seq": N}: every batch up to N was acknowledged
    batches/<seq>.json   {"batch_id", "observations"} waiting to be sent
    rejected/<seq>.json  batches the server refused as malformed, kept for inspection
    keys/<sha256>        markers of enqueue keys already taken (re-exporting a run adds nothing)

The cursor is the truth: it is written (atomically, fsync'd) before an
acknowledged batch file is deleted, so a restart never resends an
acknowledged batch and never skips an unacknowledged one.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import uuid
from collections.abc import Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from autonomy.export.earthranger import batches
from autonomy.outputs.atomic import atomic_write_json, atomic_write_text


class QueueBusyError(RuntimeError):
    """Another uploader holds the queue."""


@dataclass(frozen=True)
class QueuedBatch:
    seq: int
    batch_id: str
    observations: tuple[dict, ...]
    path: Path


class FileQueue:
    def __init__(self, directory: Path | str) -> None:
        self.directory = Path(directory)
        self._batches = self.directory / "batches"
        self._rejected = self.directory / "rejected"
        self._keys = self.directory / "keys"
        for folder in (self._batches, self._rejected, self._keys):
            folder.mkdir(parents=True, exist_ok=True)
        with self._locked(".lock"):
            identity = self.directory / "queue.json"
            if not identity.is_file():
                atomic_write_json(identity, {"queue_id": uuid.uuid4().hex})
            self.queue_id = json.loads(identity.read_text())["queue_id"]

    @contextmanager
    def _locked(self, name: str, blocking: bool = True):
        fd = os.open(self.directory / name, os.O_RDWR | os.O_CREAT, 0o600)
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | (0 if blocking else fcntl.LOCK_NB))
            except BlockingIOError:
                raise QueueBusyError(f"{self.directory}: another uploader is draining this queue") from None
            yield
        finally:
            os.close(fd)

    def uploader_lock(self):
        """Held by the one process that sends; a second one gets :class:`QueueBusyError`."""
        return self._locked(".upload.lock", blocking=False)

    @property
    def acked_seq(self) -> int:
        path = self.directory / "cursor.json"
        if not path.is_file():
            return 0
        return int(json.loads(path.read_text())["acked_seq"])

    def _seqs(self, folder: Path) -> list[int]:
        return sorted(int(p.stem) for p in folder.glob("*.json") if p.stem.isdigit())

    def enqueue(self, observations: Sequence[dict], batch_size: int, key: str | None = None) -> int:
        """Persist ``observations`` as batches after everything already queued; returns how many were added.

        With a ``key`` (e.g. the run id), a second enqueue under the same key
        adds nothing, so exporting a run twice cannot send it twice.
        """
        with self._locked(".lock"):
            marker = self._keys / hashlib.sha256(key.encode()).hexdigest() if key is not None else None
            if marker is not None and marker.exists():
                return 0
            seq = max([self.acked_seq, *self._seqs(self._batches), *self._seqs(self._rejected)])
            for chunk in batches(observations, batch_size):
                seq += 1
                batch = {"batch_id": f"{self.queue_id}-{seq}", "observations": chunk}
                atomic_write_json(self._batches / f"{seq:012d}.json", batch)
            if marker is not None:
                atomic_write_text(marker, key + "\n")
            return len(observations)

    def pending(self) -> list[QueuedBatch]:
        """Unacknowledged batches, oldest first."""
        acked = self.acked_seq
        result = []
        for seq in self._seqs(self._batches):
            path = self._batches / f"{seq:012d}.json"
            if seq <= acked:
                path.unlink(missing_ok=True)
                continue
            data = json.loads(path.read_text())
            result.append(QueuedBatch(seq, data["batch_id"], tuple(data["observations"]), path))
        return result

    def pending_observations(self) -> int:
        return sum(len(b.observations) for b in self.pending())

    def ack(self, batch: QueuedBatch) -> None:
        """Record that the server accepted ``batch``: cursor first, then the file goes."""
        with self._locked(".lock"):
            if batch.seq <= self.acked_seq:
                raise ValueError(f"batch {batch.seq} was already acknowledged")
            atomic_write_json(self.directory / "cursor.json", {"acked_seq": batch.seq})
            batch.path.unlink(missing_ok=True)

    def reject(self, batch: QueuedBatch, reason: str) -> None:
        """Set aside a batch the server will never accept, so it does not block the ones behind it."""
        with self._locked(".lock"):
            target = self._rejected / batch.path.name
            data = {"batch_id": batch.batch_id, "reason": reason, "observations": list(batch.observations)}
            atomic_write_json(target, data)
            atomic_write_json(self.directory / "cursor.json", {"acked_seq": batch.seq})
            batch.path.unlink(missing_ok=True)
