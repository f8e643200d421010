"""The WildLive tracker: LK interpolation between scheduled, windowed re-detections.

The tracker plans which windows the detector should look at and consumes
what it found; it never calls the detector, so detection can run elsewhere.

Each frame:
1. every tracklet's points move by pyramidal LK (crops around the tracks),
   started from the tracklet's expected motion; lost points, points failing
   the forward-backward check, points far from the animal's median motion and
   points that left the frame on any edge are removed; the box is the anchor
   box shifted by the mean displacement of the surviving points since the
   anchor was set;
2. detections are matched one-to-one to tracklets (PoA + 0.5 IoU, Hungarian);
3. a match adds ``score - min_detection_score`` to the tracklet's confidence;
   a trusted match (not clipped by its window) also resets the anchor, tops
   the points back up to N inside the new mask and corrects the motion prior;
   a tracklet whose region was probed but which was not found loses
   ``probe_penalty``;
4. unmatched detections not clipped by a re-detection window start new
   tracklets; tracklets end below ``end_score``, without points, or when their
   box leaves the frame.

Departures from the paper's description, each a config value: the motion
prior (``lk_motion_prior``, ``motion_init_search_px``, ``velocity_*``) and
fitted pyramid levels (``lk_fit_levels``), because zebra stripes repeat about
as often as a walking zebra moves per frame at 4K and LK from zero motion
locks one stripe off; the median-motion check (``lk_max_deviation_px``); and
track windows going first to tracklets that are unconfirmed or short of
points. On the synthetic herd_crossing benchmark (4K, 300 frames, sim-gt at
10% misses, 2% false positives, 3 px jitter) plain LK reached MOTA 0.52 /
IDF1 0.47 at one window per frame; with these, 0.94 / 0.94.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np

from perception.tracker.association import Candidate, associate, intersection_over_smaller
from perception.tracker.config import TrackerConfig
from perception.tracker.flow import match_motion, pyramid_levels, track_points
from perception.tracker.points import detection_mask, select_points, to_gray
from perception.tracker.windows import WindowScheduler, coverage, full_window
from perception.types import Detection, Track, Window, WindowKind

DetectionsByWindow = Mapping[Window, list[Detection]] | Iterable[tuple[Window, list[Detection]]]


@dataclass
class _Tracklet:
    track_id: int
    class_id: int
    class_name: str
    anchor_box: np.ndarray
    anchor_points: np.ndarray
    points: np.ndarray
    outside: np.ndarray
    score: float
    confident: bool
    first_frame: int
    last_probed: int
    last_trusted: int
    velocity: np.ndarray
    seed: tuple[np.ndarray, tuple[int, int]] | None = None

    @property
    def box(self) -> tuple[float, float, float, float]:
        shift = (self.points - self.anchor_points).mean(axis=0) if len(self.points) else np.zeros(2)
        x1, y1, x2, y2 = self.anchor_box
        return (x1 + shift[0], y1 + shift[1], x2 + shift[0], y2 + shift[1])

    def keep(self, mask: np.ndarray) -> None:
        self.points = self.points[mask]
        self.anchor_points = self.anchor_points[mask]
        self.outside = self.outside[mask]


class WildLiveTracker:
    """Harris points + pyramidal LK between re-detections, with a confidence accumulator."""

    def __init__(self, frame_size: tuple[int, int], config: TrackerConfig | None = None) -> None:
        width, height = int(frame_size[0]), int(frame_size[1])
        if width <= 0 or height <= 0:
            raise ValueError(f"frame_size must be positive (width, height), got {frame_size!r}")
        self.config = config or TrackerConfig()
        self.width, self.height = width, height
        self.scheduler = WindowScheduler(width, height, self.config)
        self._tracklets: list[_Tracklet] = []
        self._next_id = 1
        self._prev_gray: np.ndarray | None = None
        self._frame = 0
        self.blank_frames = 0

    @property
    def coverage_period(self) -> int:
        return self.scheduler.coverage_period

    def needs_full_scan(self, frame_index: int) -> bool:
        interval = self.config.reinit_interval
        return frame_index <= 1 or self._prev_gray is None or (interval > 0 and (frame_index - 1) % interval == 0)

    def plan_windows(self, frame_index: int) -> list[Window]:
        """Windows the caller should run the detector on for frame ``frame_index`` (1-based).

        A FULL window asks for a sliced full-frame detection (frame 1 and re-initialisation).
        """
        if self.needs_full_scan(frame_index):
            return [full_window(self.width, self.height)]
        # Unconfirmed tracklets and those whose points are running out wait less for a track window:
        # the first need evidence, the second a re-detection to top their points up before they end.
        cfg = self.config
        priorities = [
            (
                t.track_id,
                t.box,
                (frame_index - t.last_probed)
                * (1.0 if t.confident else cfg.unconfirmed_probe_boost)
                * (cfg.points_per_track / max(len(t.points), 1)),
            )
            for t in self._tracklets
        ]
        return self.scheduler.plan(priorities)

    def update(self, frame: np.ndarray, detections_by_window: DetectionsByWindow) -> list[Track]:
        """Advance to ``frame`` using the detections found in the planned windows; returns live tracks."""
        if frame.shape[0] != self.height or frame.shape[1] != self.width:
            raise ValueError(
                f"frame is {frame.shape[1]}x{frame.shape[0]}, the tracker was made for {self.width}x{self.height}"
            )
        self._frame += 1
        pairs = list(detections_by_window.items() if isinstance(detections_by_window, Mapping) else detections_by_window)
        gray = to_gray(frame)
        if float(gray[::8, ::8].std()) < self.config.blank_frame_std:
            # A blank frame carries no motion and no animals: keep the state for the next real frame.
            self.blank_frames += 1
            return self.tracks()
        if self._prev_gray is not None:
            self._propagate(self._prev_gray, gray)
        self._prev_gray = gray
        detections = [(window, det) for window, dets in pairs for det in dets]
        matched = self._associate(gray, detections)
        self._penalise_unfound([w for w, _ in pairs], matched)
        self._start_tracklets(gray, detections, matched)
        self._tracklets = [t for t in self._tracklets if t.score >= self.config.end_score and len(t.points)]
        return self.tracks()

    def tracks(self) -> list[Track]:
        out = []
        for t in self._tracklets:
            x1, y1, x2, y2 = t.box
            box = (max(x1, 0.0), max(y1, 0.0), min(x2, float(self.width)), min(y2, float(self.height)))
            if box[2] <= box[0] or box[3] <= box[1]:
                continue
            out.append(
                Track(
                    track_id=t.track_id,
                    box=box,
                    class_id=t.class_id,
                    class_name=t.class_name,
                    points=t.points.copy(),
                    score=float(t.score),
                    confident=t.confident,
                    age=self._frame - t.first_frame,
                )
            )
        return out

    def _propagate(self, prev_gray: np.ndarray, gray: np.ndarray) -> None:
        cfg = self.config
        for t in self._tracklets:
            if t.seed is not None:
                mask, origin = t.seed
                t.seed = None
                found = match_motion(prev_gray, gray, mask, origin, cfg.motion_init_search_px)
                if found is not None:
                    t.velocity = found
        motions = [t.velocity for t in self._tracklets] if cfg.lk_motion_prior else None
        levels = [pyramid_levels(t.box, cfg) for t in self._tracklets]
        moved = track_points(prev_gray, gray, [t.points for t in self._tracklets], cfg, motions, levels)
        survivors = []
        for t, (points, keep) in zip(self._tracklets, moved):
            inside = (points[:, 0] >= 0) & (points[:, 0] < self.width) & (points[:, 1] >= 0) & (points[:, 1] < self.height)
            survived = keep & inside
            if survived.any():
                shift = np.median(points[survived] - t.points[survived], axis=0)
                t.velocity = (1.0 - cfg.velocity_lk_weight) * t.velocity + cfg.velocity_lk_weight * shift
            t.points = points
            t.keep(survived)
            if not len(t.points):
                continue
            x1, y1, x2, y2 = t.box
            if x2 <= 0 or y2 <= 0 or x1 >= self.width or y1 >= self.height:
                continue
            survivors.append(t)
        self._tracklets = survivors

    def _associate(self, gray: np.ndarray, detections: list[tuple[Window, Detection]]) -> dict[int, int]:
        cfg = self.config
        candidates = [Candidate(t.box, t.points) for t in self._tracklets]
        pairs = associate(candidates, detections, cfg.min_poa, cfg.iou_weight)
        matched = {ti: dj for ti, dj in pairs}
        claimed = {dj: ti for ti, dj in pairs}
        for ti, dj in pairs:
            t = self._tracklets[ti]
            window, det = detections[dj]
            t.score = min(t.score + det.score - cfg.min_detection_score, cfg.score_cap)
            t.last_probed = self._frame
            if t.score >= cfg.confirm_score:
                t.confident = True
            if not det.at_window_edge:
                self._refresh(gray, t, det, [detections[j][1] for j, owner in claimed.items() if owner != ti])
        return matched

    def _refresh(self, gray: np.ndarray, t: _Tracklet, det: Detection, others: list[Detection]) -> None:
        """Point upkeep after a trusted match, then reset the anchor to the detection."""
        cfg = self.config
        # Alpha-beta velocity: the miss between prediction and detection, spread over the frames since the last
        # trusted one, corrects LK's starting guess (repetitive stripes alias LK when it starts from zero motion).
        elapsed = self._frame - t.last_trusted
        if elapsed > 0:
            miss = _centre(det.box) - _centre(t.box)
            t.velocity = t.velocity + miss / (elapsed + cfg.velocity_gain_frames)
        t.last_trusted = self._frame
        own = det.contains(t.points)
        t.outside = np.where(own, 0, t.outside + 1)
        keep = t.outside < cfg.point_outside_probes
        for other in others:
            keep &= ~other.contains(t.points)
        t.keep(keep)
        missing = cfg.points_per_track - len(t.points)
        if missing > 0:
            extra = select_points(gray, det, missing, cfg, existing=t.points)
            t.points = np.concatenate([t.points, extra]).astype(np.float32)
            t.outside = np.concatenate([t.outside, np.zeros(len(extra), dtype=np.int64)])
        t.anchor_points = t.points.copy()
        t.anchor_box = np.asarray(det.box, dtype=np.float64)
        t.class_id, t.class_name = det.class_id, det.class_name

    def _seed(self, det: Detection, shape: tuple[int, int]) -> tuple[np.ndarray, tuple[int, int]] | None:
        if self.config.motion_init_search_px == 0 or not self.config.lk_motion_prior:
            return None
        mask, x0, y0 = detection_mask(det, shape)
        return (mask, (x0, y0)) if mask.size else None

    def _penalise_unfound(self, windows: list[Window], matched: dict[int, int]) -> None:
        if not windows:
            return
        for i, t in enumerate(self._tracklets):
            if i in matched:
                continue
            box = t.box
            if max(coverage(box, w) for w in windows) >= self.config.probe_min_coverage:
                t.score -= self.config.probe_penalty
                t.last_probed = self._frame

    def _start_tracklets(self, gray: np.ndarray, detections: list[tuple[Window, Detection]], matched: dict[int, int]) -> None:
        cfg = self.config
        used = set(matched.values())
        boxes = [t.box for t in self._tracklets]
        # A detection clipped by a re-detection window has the wrong box for a new tracklet's anchor, and
        # the animal is seen whole in another window soon; a full sliced scan has no other window, so its
        # merged boxes may start tracklets. Strongest first, so the best view of an animal starts it.
        order = sorted(
            (
                j
                for j, (window, det) in enumerate(detections)
                if j not in used and (not det.at_window_edge or window.kind is WindowKind.FULL)
            ),
            key=lambda j: (-detections[j][1].score, j),
        )
        for j in order:
            _, det = detections[j]
            if det.score < cfg.new_track_min_score or det.area < cfg.new_track_min_area:
                continue
            if any(intersection_over_smaller(det.box, b) > cfg.new_track_max_overlap for b in boxes):
                continue
            points = select_points(gray, det, cfg.points_per_track, cfg)
            if not len(points):
                continue
            score = min(det.score - cfg.min_detection_score, cfg.score_cap)
            self._tracklets.append(
                _Tracklet(
                    track_id=self._next_id,
                    class_id=det.class_id,
                    class_name=det.class_name,
                    anchor_box=np.asarray(det.box, dtype=np.float64),
                    anchor_points=points.copy(),
                    points=points,
                    outside=np.zeros(len(points), dtype=np.int64),
                    score=score,
                    confident=score >= cfg.confirm_score,
                    first_frame=self._frame,
                    last_probed=self._frame,
                    last_trusted=self._frame,
                    velocity=np.zeros(2),
                    seed=self._seed(det, gray.shape[:2]),
                )
            )
            self._next_id += 1
            boxes.append(det.box)


def _centre(box) -> np.ndarray:
    return np.array([(box[0] + box[2]) / 2.0, (box[1] + box[3]) / 2.0])


def run_detector(detector, frame: np.ndarray, windows: list[Window]) -> list[tuple[Window, list[Detection]]]:
    """Run ``detector`` on the planned windows: sliced detection for FULL, windowed for the rest."""
    out: list[tuple[Window, list[Detection]]] = []
    grid = [w for w in windows if w.kind is not WindowKind.FULL]
    for window in windows:
        if window.kind is WindowKind.FULL:
            out.append((window, list(detector.detect_sliced(frame))))
    if grid:
        out.extend(zip(grid, (list(d) for d in detector.detect_windows(frame, grid))))
    return out
