"""Running a baseline over a MOT detection sequence."""

from __future__ import annotations

import numpy as np

from perception.baselines.base import BaselineTracker
from perception.motio import mot_rows, stack_rows

_FRAME, _BOX, _SCORE = 0, slice(2, 6), 6


def detections_by_frame(rows: np.ndarray, last_frame: int | None = None):
    """Yield (frame, (N, 5) x1, y1, x2, y2, score) for every frame 1..last, empty ones included.

    ``rows`` are MOT rows ``frame, id, x, y, w, h, score, ...`` as perception.motio.read_mot
    returns them; ``last_frame`` defaults to the last frame that has a row.
    """
    rows = np.asarray(rows, dtype=np.float64)
    if rows.size == 0:
        rows = np.zeros((0, 7))
    if rows.ndim != 2 or rows.shape[1] < 7:
        raise ValueError(f"detection rows must be MOT rows with at least 7 columns, got shape {rows.shape}")
    frames = rows[:, _FRAME].astype(np.int64)
    if last_frame is None:
        last_frame = int(frames.max()) if len(frames) else 0
    elif len(frames) and frames.max() > last_frame:
        raise ValueError(f"detection rows reach frame {frames.max()}, past last_frame {last_frame}")
    order = np.argsort(frames, kind="stable")
    rows, frames = rows[order], frames[order]
    starts = np.searchsorted(frames, np.arange(1, last_frame + 2))
    for frame in range(1, last_frame + 1):
        chunk = rows[starts[frame - 1] : starts[frame]]
        dets = np.empty((len(chunk), 5))
        dets[:, :4] = chunk[:, _BOX]
        dets[:, 2:4] += dets[:, 0:2]
        dets[:, 4] = chunk[:, _SCORE]
        yield frame, dets


def run_on_detection_rows(tracker: BaselineTracker, rows: np.ndarray, last_frame: int | None = None) -> np.ndarray:
    """Track a whole detection sequence; MOT rows ``frame, id, x, y, w, h, score, -1, -1, -1``.

    ``update`` is called once for every frame from 1 to ``last_frame`` (default: the last
    frame with a detection), frames without detections included, as the trackers require.
    The score column is the track's score for ByteTrack and 1 for SORT and OC-SORT, as the
    reference implementations write it.
    """
    return stack_rows(
        [mot_rows(frame, tracker.update_scored(dets)) for frame, dets in detections_by_frame(rows, last_frame)]
    )
