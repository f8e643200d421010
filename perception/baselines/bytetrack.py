"""ByteTrack (Zhang et al., 2022): associate every detection box, low-score ones second.

Behaviour follows ifzhang/ByteTrack's ``BYTETracker``:

1. Confirmed and lost tracks are predicted and matched to the high-score detections
   (score > ``track_thresh``) on IoU fused with the detection score.
2. Confirmed tracks still unmatched are matched to the low-score detections
   (``low_score_thresh`` < score < ``track_thresh``) on plain IoU; the rest become lost.
3. Unconfirmed tracks (born last frame, not predicted) are matched to the remaining
   high-score detections; unmatched ones are dropped.
4. A remaining detection with score >= ``track_thresh + 0.1`` starts an unconfirmed
   track (confirmed at once on the first frame).
5. Lost tracks are dropped after ``track_buffer`` frames (scaled by ``frame_rate / 30``).

IoU uses the reference's inclusive-pixel convention. A lost track that expires stays
matchable for one more frame, and a track that was once dropped is dropped at once
if it is lost again: both are the reference's list bookkeeping, kept so that outputs
agree with it.
"""

from __future__ import annotations

from enum import Enum

import numpy as np

from perception.baselines.assignment import capped_min_assignment
from perception.baselines.base import BaselineTracker, require
from perception.baselines.geometry import iou_inclusive
from perception.baselines.kalman import xyah_initiate, xyah_multi_predict, xyah_update


class _State(Enum):
    TRACKED = 1
    LOST = 2
    REMOVED = 3


def _xyxy_to_tlwh(box: np.ndarray) -> np.ndarray:
    tlwh = np.asarray(box, dtype=np.float64).copy()
    tlwh[2:] -= tlwh[:2]
    return tlwh


def _tlwh_to_xyxy(tlwh: np.ndarray) -> np.ndarray:
    box = tlwh.copy()
    box[2:] += box[:2]
    return box


def _tlwh_to_xyah(tlwh: np.ndarray) -> np.ndarray:
    xyah = tlwh.copy()
    xyah[:2] += xyah[2:] / 2
    xyah[2] /= xyah[3]
    return xyah


class _Candidate:
    """One detection of this frame: its box kept as top-left, width, height like the reference."""

    __slots__ = ("tlwh", "score")

    def __init__(self, box: np.ndarray, score: float) -> None:
        self.tlwh = _xyxy_to_tlwh(box)
        self.score = float(score)

    @property
    def xyxy(self) -> np.ndarray:
        return _tlwh_to_xyxy(self.tlwh)


class _ByteTrack:
    def __init__(self, candidate: _Candidate, track_id: int, frame: int) -> None:
        self.track_id = track_id
        self.mean, self.covariance = xyah_initiate(_tlwh_to_xyah(candidate.tlwh))
        self.score = candidate.score
        self.state = _State.TRACKED
        self.is_activated = frame == 1
        self.frame = frame
        self.start_frame = frame

    def update(self, candidate: _Candidate, frame: int) -> None:
        self.mean, self.covariance = xyah_update(self.mean, self.covariance, _tlwh_to_xyah(candidate.tlwh))
        self.state = _State.TRACKED
        self.is_activated = True
        self.frame = frame
        self.score = candidate.score

    @property
    def tlwh(self) -> np.ndarray:
        tlwh = self.mean[:4].copy()
        tlwh[2] *= tlwh[3]
        tlwh[:2] -= tlwh[2:] / 2
        return tlwh

    @property
    def xyxy(self) -> np.ndarray:
        return _tlwh_to_xyxy(self.tlwh)


def _iou_cost(tracks: list, candidates: list) -> np.ndarray:
    return 1 - iou_inclusive([t.xyxy for t in tracks], [c.xyxy for c in candidates])


def _fuse_score(cost: np.ndarray, candidates: list[_Candidate]) -> np.ndarray:
    """Cost 1 - IoU * score, so a confident detection wins a tie in overlap."""
    if cost.size == 0:
        return cost
    scores = np.array([c.score for c in candidates])[None, :]
    return 1 - (1 - cost) * scores


def _union(first: list[_ByteTrack], second: list[_ByteTrack]) -> list[_ByteTrack]:
    seen = {t.track_id for t in first}
    out = list(first)
    for track in second:
        if track.track_id not in seen:
            seen.add(track.track_id)
            out.append(track)
    return out


def _without(tracks: list[_ByteTrack], ids: set[int]) -> list[_ByteTrack]:
    by_id = {t.track_id: t for t in tracks}
    return [t for i, t in by_id.items() if i not in ids]


class ByteTrackTracker(BaselineTracker):
    """ByteTrack with the reference defaults (``track_thresh=0.6``, ``track_buffer=30``,
    ``match_thresh=0.9``, ``frame_rate=30``, score fusion on, as for MOT17)."""

    name = "bytetrack"

    def __init__(
        self,
        track_thresh: float = 0.6,
        track_buffer: int = 30,
        match_thresh: float = 0.9,
        frame_rate: float = 30,
        low_score_thresh: float = 0.1,
        new_track_margin: float = 0.1,
        second_match_thresh: float = 0.5,
        unconfirmed_match_thresh: float = 0.7,
        fuse_score: bool = True,
    ) -> None:
        require(
            0.0 <= low_score_thresh < track_thresh <= 1.0,
            f"need 0 <= low_score_thresh < track_thresh <= 1, got {low_score_thresh} and {track_thresh}",
        )
        require(
            int(track_buffer) == track_buffer and track_buffer >= 0,
            f"track_buffer must be an integer >= 0, got {track_buffer}",
        )
        require(frame_rate > 0, f"frame_rate must be > 0, got {frame_rate}")
        require(new_track_margin >= 0, f"new_track_margin must be >= 0, got {new_track_margin}")
        for label, value in (
            ("match_thresh", match_thresh),
            ("second_match_thresh", second_match_thresh),
            ("unconfirmed_match_thresh", unconfirmed_match_thresh),
        ):
            require(0.0 < value <= 1.0, f"{label} is a maximum cost 1 - IoU and must be in (0, 1], got {value}")
        self.track_thresh = float(track_thresh)
        self.low_score_thresh = float(low_score_thresh)
        self.new_track_thresh = self.track_thresh + float(new_track_margin)
        self.match_thresh = float(match_thresh)
        self.second_match_thresh = float(second_match_thresh)
        self.unconfirmed_match_thresh = float(unconfirmed_match_thresh)
        self.max_time_lost = int(frame_rate / 30.0 * track_buffer)
        self.fuse_score = bool(fuse_score)
        self._tracked: list[_ByteTrack] = []
        self._lost: list[_ByteTrack] = []
        self._removed_ids: set[int] = set()
        self._frame = 0
        self._last_id = 0

    def _step(self, detections: np.ndarray) -> list[tuple[np.ndarray, int, float]]:
        self._frame += 1
        frame = self._frame
        scores = detections[:, 4]
        high = [_Candidate(d[:4], d[4]) for d in detections[scores > self.track_thresh]]
        low_mask = (scores > self.low_score_thresh) & (scores < self.track_thresh)
        low = [_Candidate(d[:4], d[4]) for d in detections[low_mask]]

        unconfirmed = [t for t in self._tracked if not t.is_activated]
        confirmed = [t for t in self._tracked if t.is_activated]
        pool = _union(confirmed, self._lost)
        self._predict(pool)
        activated: list[_ByteTrack] = []
        refound: list[_ByteTrack] = []
        newly_lost: list[_ByteTrack] = []
        newly_removed: list[_ByteTrack] = []

        cost = _iou_cost(pool, high)
        if self.fuse_score:
            cost = _fuse_score(cost, high)
        first = capped_min_assignment(cost, self.match_thresh)
        for trk, det in first.matches:
            track = pool[trk]
            (activated if track.state is _State.TRACKED else refound).append(track)
            track.update(high[det], frame)

        remaining = [pool[i] for i in first.unmatched_rows if pool[i].state is _State.TRACKED]
        second = capped_min_assignment(_iou_cost(remaining, low), self.second_match_thresh)
        for trk, det in second.matches:
            remaining[trk].update(low[det], frame)
            activated.append(remaining[trk])
        for trk in second.unmatched_rows:
            remaining[trk].state = _State.LOST
            newly_lost.append(remaining[trk])

        left = [high[i] for i in first.unmatched_cols]
        cost = _iou_cost(unconfirmed, left)
        if self.fuse_score:
            cost = _fuse_score(cost, left)
        third = capped_min_assignment(cost, self.unconfirmed_match_thresh)
        for trk, det in third.matches:
            unconfirmed[trk].update(left[det], frame)
            activated.append(unconfirmed[trk])
        for trk in third.unmatched_rows:
            unconfirmed[trk].state = _State.REMOVED
            newly_removed.append(unconfirmed[trk])

        for det in third.unmatched_cols:
            if left[det].score < self.new_track_thresh:
                continue
            self._last_id += 1
            activated.append(_ByteTrack(left[det], self._last_id, frame))

        for track in self._lost:
            if frame - track.frame > self.max_time_lost:
                track.state = _State.REMOVED
                newly_removed.append(track)

        tracked = [t for t in self._tracked if t.state is _State.TRACKED]
        tracked = _union(_union(tracked, activated), refound)
        lost = _without(self._lost, {t.track_id for t in tracked}) + newly_lost
        lost = _without(lost, self._removed_ids)
        self._removed_ids.update(t.track_id for t in newly_removed)
        self._tracked, self._lost = self._drop_duplicates(tracked, lost)
        return [(t.xyxy, t.track_id, t.score) for t in self._tracked if t.is_activated]

    @staticmethod
    def _predict(tracks: list[_ByteTrack]) -> None:
        if not tracks:
            return
        means = np.asarray([t.mean.copy() for t in tracks])
        for mean, track in zip(means, tracks):
            if track.state is not _State.TRACKED:
                mean[7] = 0  # a lost box keeps its height
        means, covariances = xyah_multi_predict(means, np.asarray([t.covariance for t in tracks]))
        for track, mean, covariance in zip(tracks, means, covariances):
            track.mean, track.covariance = mean, covariance

    @staticmethod
    def _drop_duplicates(tracked: list[_ByteTrack], lost: list[_ByteTrack]) -> tuple[list, list]:
        """Of a tracked and a lost track overlapping at IoU > 0.85, keep the longer-lived one."""
        close = np.nonzero(_iou_cost(tracked, lost) < 0.15)
        drop_tracked, drop_lost = set(), set()
        for p, q in zip(*close):
            if tracked[p].frame - tracked[p].start_frame > lost[q].frame - lost[q].start_frame:
                drop_lost.add(q)
            else:
                drop_tracked.add(p)
        return (
            [t for i, t in enumerate(tracked) if i not in drop_tracked],
            [t for i, t in enumerate(lost) if i not in drop_lost],
        )
