"""OC-SORT (Cao et al., 2023): SORT made observation-centric.

Behaviour follows noahcao/OC_SORT's ``OCSort`` with IoU association and no BYTE stage:

* Detections with score > ``det_thresh`` are used; the rest are ignored.
* Velocity direction consistency (OCM): the association cost adds, weighted by
  ``inertia`` and the detection score, how well the direction from a track's
  observation ``delta_t`` frames back to each detection agrees with the track's
  observed direction of motion.
* Observation-centric recovery (OCR): tracks still unmatched get a second chance
  against their last observed box instead of their prediction.
* Observation-centric re-update (ORU): when a lost track is observed again, its
  filter is rewound to the frame it was lost and re-run over a straight-line virtual
  path between the two observations, so the time without detections does not leave
  it with a drifted velocity.
* The output box is the last observation; a track is reported under SORT's
  ``min_hits`` rule and deleted after more than ``max_age`` frames without a match.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from perception.baselines.assignment import gated_max_assignment
from perception.baselines.base import BaselineTracker, require
from perception.baselines.geometry import iou, xysr_to_xyxy, xyxy_to_xysr
from perception.baselines.kalman import BoxFilter

_HEIGHT_EPSILON = 1e-6  # OC-SORT's guard in the aspect ratio w / (h + eps)


def _direction(from_box: np.ndarray, to_box: np.ndarray) -> np.ndarray:
    """Unit (dy, dx) vector between box centres."""
    dx = (to_box[0] + to_box[2]) / 2.0 - (from_box[0] + from_box[2]) / 2.0
    dy = (to_box[1] + to_box[3]) / 2.0 - (from_box[1] + from_box[3]) / 2.0
    return np.array([dy, dx]) / (np.sqrt(dy**2 + dx**2) + 1e-6)


class _ReupdatingFilter(BoxFilter):
    """``BoxFilter`` that can rewind to the frame an observation was first missed (ORU)."""

    def __init__(self, measurement: np.ndarray) -> None:
        super().__init__(measurement)
        self._observed = False
        self._saved: tuple[np.ndarray, np.ndarray] | None = None
        self._last_measurement: np.ndarray | None = None
        self._steps = 0  # one per frame after birth: an observation or a miss
        self._last_step = -1

    def miss(self) -> None:
        if self._observed:
            self._saved = (self.state.copy(), self.covariance.copy())
        self._observed = False
        self._steps += 1

    def observe(self, measurement: np.ndarray) -> None:
        step = self._steps
        self._steps += 1
        if not self._observed and self._saved is not None:
            self._reupdate(measurement, step)
        else:
            self._last_measurement, self._last_step = measurement, step
        self._observed = True
        self.update(measurement)

    def _reupdate(self, measurement: np.ndarray, step: int) -> None:
        self.state, self.covariance = self._saved
        self._saved = None
        x1, y1, s1, r1 = self._last_measurement.flatten()
        x2, y2, s2, r2 = measurement.flatten()
        w1, h1 = np.sqrt(s1 * r1), np.sqrt(s1 / r1)
        w2, h2 = np.sqrt(s2 * r2), np.sqrt(s2 / r2)
        gap = step - self._last_step
        dx, dy, dw, dh = (x2 - x1) / gap, (y2 - y1) / gap, (w2 - w1) / gap, (h2 - h1) / gap
        for i in range(gap):
            w, h = w1 + (i + 1) * dw, h1 + (i + 1) * dh
            virtual = np.array([x1 + (i + 1) * dx, y1 + (i + 1) * dy, w * h, w / float(h)]).reshape((4, 1))
            self.update(virtual)
            if i != gap - 1:
                self.predict()
        # the reference re-anchors on the virtual box, not on the measurement itself
        self._last_measurement, self._last_step = virtual, step


class _OcTrack:
    def __init__(self, detection: np.ndarray, track_id: int, delta_t: int) -> None:
        self.filter = _ReupdatingFilter(xyxy_to_xysr(detection, _HEIGHT_EPSILON))
        self.track_id = track_id
        self.delta_t = delta_t
        self.frames_since_update = 0
        self.hit_streak = 0
        self.age = 0
        self.last_observation: np.ndarray | None = None  # x1, y1, x2, y2, score
        self.observations: dict[int, np.ndarray] = {}  # by age, the last delta_t frames only
        self.velocity = np.zeros(2)

    def predict(self) -> np.ndarray:
        state = self.filter.state
        if state[6] + state[2] <= 0:  # the area would turn negative
            state[6] *= 0.0
        self.filter.predict()
        self.age += 1
        if self.frames_since_update > 0:
            self.hit_streak = 0
        self.frames_since_update += 1
        return xysr_to_xyxy(self.filter.state)

    def observation_before(self, age: int) -> np.ndarray | None:
        """The observation ``delta_t`` frames before ``age``, or the nearest later one, or the last."""
        for lag in range(self.delta_t, 0, -1):
            if age - lag in self.observations:
                return self.observations[age - lag]
        return self.last_observation

    def observe(self, detection: np.ndarray) -> None:
        if self.last_observation is not None:
            self.velocity = _direction(self.observation_before(self.age), detection)
        self.last_observation = detection
        self.observations[self.age] = detection
        for old in [a for a in self.observations if a <= self.age - self.delta_t]:
            del self.observations[old]
        self.frames_since_update = 0
        self.hit_streak += 1
        self.filter.observe(xyxy_to_xysr(detection, _HEIGHT_EPSILON))

    def miss(self) -> None:
        self.filter.miss()

    @property
    def box(self) -> np.ndarray:
        if self.last_observation is None:
            return xysr_to_xyxy(self.filter.state)
        return self.last_observation[:4]


class OcSortTracker(BaselineTracker):
    """OC-SORT with the reference defaults ``det_thresh=0.6``, ``max_age=30``, ``min_hits=3``,
    ``iou_threshold=0.3``, ``delta_t=3``, ``inertia=0.2``."""

    name = "ocsort"

    def __init__(
        self,
        det_thresh: float = 0.6,
        max_age: int = 30,
        min_hits: int = 3,
        iou_threshold: float = 0.3,
        delta_t: int = 3,
        inertia: float = 0.2,
    ) -> None:
        require(0.0 <= det_thresh <= 1.0, f"det_thresh must be in [0, 1], got {det_thresh}")
        require(int(max_age) == max_age and max_age >= 0, f"max_age must be an integer >= 0, got {max_age}")
        require(int(min_hits) == min_hits and min_hits >= 0, f"min_hits must be an integer >= 0, got {min_hits}")
        require(0.0 <= iou_threshold <= 1.0, f"iou_threshold must be in [0, 1], got {iou_threshold}")
        require(int(delta_t) == delta_t and delta_t >= 1, f"delta_t must be an integer >= 1, got {delta_t}")
        require(inertia >= 0.0, f"inertia must be >= 0, got {inertia}")
        self.det_thresh = float(det_thresh)
        self.max_age = int(max_age)
        self.min_hits = int(min_hits)
        self.iou_threshold = float(iou_threshold)
        self.delta_t = int(delta_t)
        self.inertia = float(inertia)
        self._tracks: list[_OcTrack] = []
        self._frame_count = 0
        self._last_id = 0

    def _step(self, detections: np.ndarray) -> list[tuple[np.ndarray, int, float]]:
        self._frame_count += 1
        dets = detections[detections[:, 4] > self.det_thresh]
        predicted = [track.predict() for track in self._tracks]
        alive = [not np.any(np.isnan(box)) for box in predicted]
        self._tracks = [t for t, ok in zip(self._tracks, alive) if ok]
        predicted_boxes = np.asarray([b for b, ok in zip(predicted, alive) if ok]).reshape(-1, 4)

        if self._tracks:
            unmatched_dets, unmatched_trks = self._associate(dets, predicted_boxes)
            unmatched_dets, unmatched_trks = self._recover(dets, unmatched_dets, unmatched_trks)
            for trk in unmatched_trks:
                self._tracks[trk].miss()
        else:
            unmatched_dets = np.arange(len(dets))
        for det in unmatched_dets:
            self._last_id += 1
            self._tracks.append(_OcTrack(dets[det], self._last_id, self.delta_t))

        outputs = []
        for track in self._tracks:
            confirmed = track.hit_streak >= self.min_hits or self._frame_count <= self.min_hits
            if track.frames_since_update < 1 and confirmed:
                outputs.append((track.box, track.track_id, 1.0))
        self._tracks = [t for t in self._tracks if t.frames_since_update <= self.max_age]
        return outputs

    def _associate(self, dets: np.ndarray, predicted_boxes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """First round: IoU with predictions plus the direction-consistency bonus."""
        overlaps = iou(dets, predicted_boxes)
        assignment = gated_max_assignment(overlaps, self.iou_threshold, overlaps + self._direction_bonus(dets))
        for det, trk in assignment.matches:
            self._tracks[trk].observe(dets[det])
        return assignment.unmatched_rows, assignment.unmatched_cols

    def _direction_bonus(self, dets: np.ndarray) -> np.ndarray:
        """(dets, tracks) inertia * score * (pi/2 - angle) / pi between each track's motion
        direction and the direction from its earlier observation to each detection."""
        bonus = np.zeros((len(dets), len(self._tracks)))
        centres = np.stack([(dets[:, 0] + dets[:, 2]) / 2.0, (dets[:, 1] + dets[:, 3]) / 2.0], axis=1)
        for column, track in enumerate(self._tracks):
            previous = track.observation_before(track.age)
            if previous is None:
                continue
            dx = centres[:, 0] - (previous[0] + previous[2]) / 2.0
            dy = centres[:, 1] - (previous[1] + previous[3]) / 2.0
            norm = np.sqrt(dx**2 + dy**2) + 1e-6
            cosine = np.clip(track.velocity[1] * (dx / norm) + track.velocity[0] * (dy / norm), -1, 1)
            angle = (np.pi / 2.0 - np.abs(np.arccos(cosine))) / np.pi
            bonus[:, column] = angle * self.inertia * dets[:, 4]
        return bonus

    def _recover(self, dets: np.ndarray, unmatched_dets: np.ndarray, unmatched_trks: np.ndarray):
        """Second round (OCR): leftover detections against the leftover tracks' last observations."""
        if len(unmatched_dets) == 0 or len(unmatched_trks) == 0:
            return unmatched_dets, unmatched_trks
        last_boxes = np.asarray([self._last_box(self._tracks[t]) for t in unmatched_trks])
        overlaps = iou(dets[unmatched_dets], last_boxes)
        if overlaps.max() <= self.iou_threshold:
            return unmatched_dets, unmatched_trks
        rows, cols = linear_sum_assignment(-overlaps)
        taken_dets, taken_trks = [], []
        for r, c in zip(rows, cols):
            if overlaps[r, c] < self.iou_threshold:
                continue
            self._tracks[unmatched_trks[c]].observe(dets[unmatched_dets[r]])
            taken_dets.append(unmatched_dets[r])
            taken_trks.append(unmatched_trks[c])
        return np.setdiff1d(unmatched_dets, taken_dets), np.setdiff1d(unmatched_trks, taken_trks)

    @staticmethod
    def _last_box(track: _OcTrack) -> np.ndarray:
        # a track never matched since birth has no observation: it overlaps nothing
        if track.last_observation is None:
            return np.array([-1.0, -1.0, -1.0, -1.0])
        return track.last_observation[:4]
