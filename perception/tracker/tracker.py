"""The WildLive tracker: LK interpolation between scheduled, windowed re-detections.

The tracker plans which windows the detector should look at and consumes
what it found; it never calls the detector, so detection can run elsewhere.

Each frame:
1. every tracklet's points move by pyramidal LK (crops around the tracks),
   started from where the camera's motion carried the ground under them plus
   the animal's own expected motion over the ground (perception.tracker.
   camera_motion; on a frame sharing no ground with the one before, every
   tracklet coasts); lost points, points failing
   the forward-backward check, points far from the animal's median motion and
   points that left the frame on any edge are removed; the box is the anchor
   box shifted by the mean displacement of the surviving points since the
   anchor was set; a tracklet whose points were all lost at once (and which
   has been seen twice, so its motion is measured) coasts on its motion
   prior, unreported, for up to ``max_coast_frames`` until a re-detection
   gives it new points;
2. detections are matched one-to-one to tracklets (PoA + 0.5 IoU, Hungarian); a
   whole detection and a tracklet PoA leaves apart are then matched by box
   overlap, by centre distance, or by the detection lying inside the tracklet's
   box (a tracklet whose points slid onto the ground, a small animal that turned);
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
locks one stripe off; the median-motion check (``lk_max_deviation_px``);
coasting (``max_coast_frames``), which keeps identities through frames where
LK fails; track windows going first to tracklets that are unconfirmed or short of
points; and the camera's own motion (``camera_motion*``), without which a
gimbal step leaves the boxes on the ground their animals left. On the
synthetic herd_crossing benchmark (4K, 300 frames, sim-gt at 10% misses, 2%
false positives, 3 px jitter) plain LK reached MOTA 0.52 / IDF1 0.47 at one
window per frame; with these, 0.94 / 0.94.

Late detections. ``update`` is ``advance`` (LK to the new frame) followed by
``apply_detections`` for that same frame. A threaded pipeline calls them
apart: it advances every frame and applies a detection when it arrives, up
to ``max_detection_lag_frames`` later, naming the frame it was computed on.
The tracker keeps each tracklet's point positions per frame (and the grey
frames) for that long, so a late detection is matched against where the
tracks were on its own frame; a reset anchor is carried to now by the motion
the points made since (the box is anchor box + mean point displacement since
the anchor frame), new points by the same stored motion, and a new tracklet's
points by LK over the stored frames.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from perception.detection import Detector, FrameContext
from perception.tracker.association import (
    Candidate,
    association,
    inside_pairs,
    intersection_over_smaller,
    near_pairs,
    overlap_pairs,
)
from perception.tracker.camera_motion import STILL, CameraMotion, CameraMotionEstimator
from perception.tracker.config import TrackerConfig
from perception.tracker.lost import LostTracks
from perception.tracker.flow import lk_velocity_trust, match_motion, pyramid_levels, track_points, window_size
from perception.tracker.points import detection_mask, select_points, to_gray, with_estimated_mask
from perception.tracker.shape import OrientedShape, moved_box, oriented_shape
from perception.tracker.windows import WindowScheduler, coverage, full_window, track_window
from perception.tracking import DetectionsByWindow, detection_pairs
from perception.types import Box, Detection, Track, Window, WindowKind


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
    # the animal's own motion over the ground, pixels a frame; the camera's motion is added frame by frame
    velocity: np.ndarray
    sightings: int = 1
    coasting: int = 0
    shape: OrientedShape | None = None
    seed: tuple[np.ndarray, tuple[int, int]] | None = None
    point_ids: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    # frame number -> (point ids, positions) of the points alive then, ids ascending.
    trail: dict[int, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    next_point_id: int = 0
    _box_key: tuple | None = field(default=None, repr=False)
    _box: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if len(self.point_ids) != len(self.points):
            self.point_ids = np.arange(len(self.points), dtype=np.int64)
            self.next_point_id = len(self.points)

    def add_points(self, points: np.ndarray, anchors: np.ndarray) -> np.ndarray:
        """Append points (positions now, and at the anchor frame); returns their new ids."""
        ids = np.arange(self.next_point_id, self.next_point_id + len(points), dtype=np.int64)
        self.next_point_id += len(points)
        self.points = np.concatenate([self.points, points]).astype(np.float32)
        self.anchor_points = np.concatenate([self.anchor_points, anchors]).astype(np.float32)
        self.outside = np.concatenate([self.outside, np.zeros(len(points), dtype=np.int64)])
        self.point_ids = np.concatenate([self.point_ids, ids])
        return ids

    def remember(self, frame: int) -> None:
        self.trail[frame] = (self.point_ids.copy(), self.points.copy())

    def points_at(self, frame: int) -> tuple[np.ndarray, np.ndarray]:
        """Positions on ``frame`` of the current points that existed then, and which current points those are."""
        ids, positions = self.trail.get(frame, (np.zeros(0, np.int64), np.zeros((0, 2), np.float32)))
        present = np.isin(self.point_ids, ids)
        return positions[np.searchsorted(ids, self.point_ids[present])], present

    def box_at(self, points: np.ndarray, present: np.ndarray) -> tuple[float, float, float, float] | None:
        """The box on the frame where the ``present`` points stood at ``points``; None without points."""
        if not present.any():
            return None
        return moved_box(self.anchor_box, self.shape, self.anchor_points[present], points)

    @property
    def box(self) -> tuple[float, float, float, float]:
        # Asked for several times a frame; the arrays are replaced, never changed in place, when the tracklet moves.
        key = (self.points, self.anchor_points, self.anchor_box, self.shape)
        if self._box_key is None or any(x is not y for x, y in zip(key, self._box_key)):
            if not len(self.points):
                self._box = tuple(float(v) for v in self.anchor_box)
            else:
                self._box = moved_box(self.anchor_box, self.shape, self.anchor_points, self.points)
            self._box_key = key
        return self._box

    def across(self) -> float:
        """The animal's width in pixels: its mask's oriented rectangle's short side, or its box's."""
        if self.shape is not None:
            return self.shape.across
        x1, y1, x2, y2 = self.box
        return min(x2 - x1, y2 - y1)

    def keep(self, mask: np.ndarray) -> None:
        self.points = self.points[mask]
        self.anchor_points = self.anchor_points[mask]
        self.outside = self.outside[mask]
        self.point_ids = self.point_ids[mask]


@dataclass
class _View:
    """A tracklet as it stood on the frame a detection was computed on."""

    tracklet: _Tracklet
    box: tuple[float, float, float, float]
    points: np.ndarray
    present: np.ndarray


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
        self._grays: dict[int, np.ndarray] = {}
        self._camera = CameraMotionEstimator((width, height), self.config) if self.config.camera_motion else None
        # frame number -> the camera's motion from the stored frame before it
        self._motions: dict[int, CameraMotion] = {}
        self._frame = 0
        self.blank_frames = 0
        self.camera_cuts = 0
        self.dropped_detections = 0
        self._spurious: list[int] = []
        self._lost = LostTracks(self.config.reid_frames, self.config.reid_max_distance)
        # Animals seen only cut by a re-detection window's edge start no tracklet, and a grid window boundary
        # may cut them in every grid window: they get a window centred on them, remembered as (plan, box).
        self._cut_sightings: list[Box] = []
        self._served: list[tuple[int, Box]] = []
        self._plans = 0
        self._planned_through = 0

    @property
    def coverage_period(self) -> int:
        return self.scheduler.coverage_period

    @property
    def windows_per_frame(self) -> float:
        """Re-detection windows per frame: the configured rate, or the default for this frame size."""
        return self.scheduler.windows_per_frame

    @property
    def frame_number(self) -> int:
        """Frames consumed so far by update() or advance(); apply_detections() names frames by this number."""
        return self._frame

    def needs_full_scan(self, frame_index: int) -> bool:
        interval = self.config.reinit_interval
        return frame_index <= 1 or self._prev_gray is None or (interval > 0 and (frame_index - 1) % interval == 0)

    def plan_windows(self, frame_index: int) -> list[Window]:
        """Windows the caller should run the detector on for frame ``frame_index`` (1-based).

        A FULL window asks for a sliced full-frame detection (frame 1 and re-initialisation). A plan carries
        the windows of every frame since the last one planned for, so a caller that detects every other
        frame still gets windows_per_frame on average.
        """
        frames, self._planned_through = frame_index - self._planned_through, frame_index
        if self.needs_full_scan(frame_index):
            return [full_window(self.width, self.height)]
        # Tracklets unconfirmed or seen only once, and those whose points are running out, wait less for a
        # track window: the first need evidence (one strong false positive confirms itself on sight), the
        # second a re-detection to top their points up before they end.
        cfg = self.config
        priorities = [
            (
                t.track_id,
                t.box,
                (frame_index - t.last_probed)
                * _probe_boost(t, cfg)
                * (cfg.points_per_track / max(0 if t.coasting else len(t.points), 1)),
            )
            for t in self._tracklets
        ]
        windows = self.scheduler.plan(priorities, max(frames, 0))
        # Sightings are few (an animal stops being one once it is tracked), so they get windows beyond the
        # schedule's instead of its slots, as many as the schedule's own: the grid's coverage period holds,
        # and no sighting waits a cycle. A region just served is not chased again within a cycle, which bounds
        # the extra windows.
        self._plans += 1
        serve, self._cut_sightings = self._cut_sightings[: len(windows)], self._cut_sightings[len(windows) :]
        for box in serve:
            if all(coverage(box, w) < 1.0 for w in windows):
                windows.append(track_window(box, self.width, self.height, cfg.window_size))
        self._served = [(p, b) for p, b in self._served if self._plans - p < len(self.scheduler.cycle)]
        self._served += [(self._plans, b) for b in serve]
        return windows

    def update(self, frame: np.ndarray, detections_by_window: DetectionsByWindow) -> list[Track]:
        """Advance to ``frame`` using the detections found in the planned windows; returns live tracks."""
        return self.apply_detections(self.advance(frame), detections_by_window)

    def reset(self) -> None:
        """Forget every track and frame: the next frame starts afresh with a full scan."""
        self.__init__((self.width, self.height), self.config)

    def advance(self, frame: np.ndarray) -> int:
        """Move the tracks to ``frame`` by LK alone; returns its frame number for apply_detections().

        ``frame`` is BGR or already grey (a decoder's Y plane will do).
        """
        if frame.shape[0] != self.height or frame.shape[1] != self.width:
            raise ValueError(
                f"frame is {frame.shape[1]}x{frame.shape[0]}, the tracker was made for {self.width}x{self.height}"
            )
        self._frame += 1
        gray = to_gray(frame)
        if float(cv2.meanStdDev(gray[::8, ::8])[1][0, 0]) < self.config.blank_frame_std:
            # A blank frame carries no motion and no animals: keep the state for the next real frame.
            self.blank_frames += 1
            return self._frame
        motion = self._camera.update(gray, [t.box for t in self._tracklets]) if self._camera is not None else STILL
        if motion.cut:
            self.camera_cuts += 1
        oldest = self._frame - self.config.max_detection_lag_frames
        self._lost.advance(self._frame, motion, oldest)
        if self._prev_gray is not None:
            self._propagate(self._prev_gray, gray, motion)
        self._prev_gray = gray
        self._grays = {k: g for k, g in self._grays.items() if k >= oldest}
        self._grays[self._frame] = gray
        self._motions = {k: m for k, m in self._motions.items() if k >= oldest}
        self._motions[self._frame] = motion
        for t in self._tracklets:
            t.trail = {k: v for k, v in t.trail.items() if k >= oldest}
            t.remember(self._frame)
        return self._frame

    def apply_detections(self, frame_number: int, detections_by_window: DetectionsByWindow) -> list[Track]:
        """Apply detections computed on frame ``frame_number`` (this one or up to ``max_detection_lag_frames`` back).

        Detections for a blank frame, or older than the stored history, are dropped and counted in
        ``dropped_detections``. Apply them in frame order.
        """
        if frame_number < 1 or frame_number > self._frame:
            raise ValueError(f"frame_number must be in 1..{self._frame} (frames seen), got {frame_number}")
        pairs = detection_pairs(detections_by_window)
        if any(w.kind is WindowKind.FULL for w, _ in pairs):
            # A full scan sees every window: the windows due from the frames up to it are no longer owed.
            self._planned_through = max(self._planned_through, frame_number)
        if frame_number not in self._grays:
            self.dropped_detections += 1
            return self.tracks()
        self._apply(frame_number, pairs)
        return self.tracks()

    def _apply(self, frame_number: int, pairs: list[tuple[Window, list[Detection]]]) -> None:
        gray = self._grays[frame_number]
        views = self._views(frame_number)
        detections = [(window, self._looks(gray, det)) for window, dets in pairs for det in dets]
        matched = self._associate(frame_number, gray, views, detections)
        self._penalise_unfound(frame_number, views, [w for w, _ in pairs], matched)
        self._start_tracklets(frame_number, gray, views, detections, matched)
        self._keep_tracklets([t for t in self._tracklets if t.score >= self.config.end_score and len(t.points)])
        if frame_number == self._frame:
            for t in self._tracklets:
                t.remember(frame_number)

    def _views(self, frame_number: int) -> list[_View]:
        if frame_number == self._frame:
            return [_View(t, t.box, t.points, np.ones(len(t.points), bool)) for t in self._tracklets]
        views = []
        for t in self._tracklets:
            if t.first_frame > frame_number:
                continue
            points, present = t.points_at(frame_number)
            box = t.box_at(points, present)
            if box is not None:
                views.append(_View(t, box, points, present))
        return views

    def take_spurious(self) -> list[int]:
        """Ids of the tracklets that ended as false detections since the last call.

        Spurious: ended with a single sighting (confirmed on sight or never), or ended by the accumulator
        unconfirmed, so a consumer that remembers tracks after they end (the app's standoff memory) can
        forget these.
        """
        ids, self._spurious = self._spurious, []
        return ids

    def tracks(self) -> list[Track]:
        out = []
        for t in self._tracklets:
            if t.coasting:
                # A prediction kept to re-acquire the animal, not a sighting: the app remembers confirmed animals.
                continue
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

    def _propagate(
        self, prev_gray: np.ndarray, gray: np.ndarray, camera: CameraMotion, tracklets: list[_Tracklet] | None = None
    ) -> None:
        """LK from ``prev_gray`` to ``gray`` for ``tracklets`` (all by default); drops those that are lost.

        ``camera`` is the camera's motion between the two frames. Across a cut LK finds nothing true, though on
        the ground texture it may well find something: every tracklet coasts, unreported, as if LK had lost it.
        """
        cfg = self.config
        group = self._tracklets if tracklets is None else tracklets
        if camera.cut:
            alive = {id(t) for t in group if self._coast(t, camera)}
            survivors = [t for t in group if id(t) in alive and self._inside_frame(t)]
            if tracklets is None:
                self._keep_tracklets(survivors)
            return
        for t in group:
            if t.seed is not None:
                mask, origin = t.seed
                t.seed = None
                ground = (camera.moved(t.points) - t.points).mean(axis=0) if len(t.points) else np.zeros(2)
                found = match_motion(prev_gray, gray, mask, origin, cfg.motion_init_search_px, ground)
                if found is not None:
                    t.velocity = found - ground
        coasting = [t for t in group if t.coasting]
        flowing = [t for t in group if not t.coasting]
        alive = {id(t) for t in coasting if self._coast(t, camera)}
        carried = [camera.moved(t.points) for t in flowing]
        motions = [c - t.points + (t.velocity if cfg.lk_motion_prior else 0.0) for t, c in zip(flowing, carried)]
        settings = [(pyramid_levels(t.box, cfg), window_size(t.across(), cfg)) for t in flowing]
        moved = track_points(prev_gray, gray, [t.points for t in flowing], cfg, motions, settings) if flowing else []
        for t, ground, (points, keep) in zip(flowing, carried, moved):
            survived = keep & self._in_frame(points)
            if survived.any():
                own = np.median(points[survived] - ground[survived], axis=0)
                weight = cfg.velocity_lk_weight * lk_velocity_trust(t.across(), cfg.lk_window)
                t.velocity = (1.0 - weight) * t.velocity + weight * own
                t.points = points
                t.keep(survived)
                alive.add(id(t))
            elif self._coast(t, camera):
                alive.add(id(t))
        survivors = [t for t in group if id(t) in alive and self._inside_frame(t)]
        if tracklets is None:
            self._keep_tracklets(survivors)

    def _keep_tracklets(self, survivors: list[_Tracklet]) -> None:
        """Keep ``survivors``; of the others, the false detections are told apart and the confirmed animals
        remembered as lost.

        False: seen once and never again (one strong false positive confirms itself on sight), however it
        ended, or ended by the accumulator (probed where it was, and not found, until its score ran out)
        before it was confirmed. A ground patch the detector took for a zebra once at take-off, kept as an
        animal by the app's standoff memory, would otherwise bar the way home.
        """
        kept = {id(t) for t in survivors}
        for t in self._tracklets:
            if id(t) in kept:
                continue
            if t.sightings < 2 or (t.score < self.config.end_score and not t.confident):
                self._spurious.append(t.track_id)
            elif t.confident:
                self._lost.add(t.track_id, self._frame, t.box, t.velocity, t.sightings)
        self._tracklets = survivors

    def _coast(self, t: _Tracklet, camera: CameraMotion) -> bool:
        """Move a tracklet whose points LK lost on its motion prior; False once it has coasted too long.

        A crossing or motion blur can lose every point at once; a re-detection soon puts new points on the
        animal (LK is not run on the coasted points, which would lock onto the background).
        """
        predicted = (camera.moved(t.points) + t.velocity).astype(np.float32)
        # A tracklet seen once has no measured motion to coast on, and one heading out of the frame has left.
        if t.coasting >= self.config.max_coast_frames or t.sightings < 2 or not self._in_frame(predicted).any():
            t.keep(np.zeros(len(t.points), bool))
            return False
        t.coasting += 1
        t.points = predicted
        t.velocity = t.velocity * self.config.coast_velocity_decay
        return True

    def _in_frame(self, points: np.ndarray) -> np.ndarray:
        return (points[:, 0] >= 0) & (points[:, 0] < self.width) & (points[:, 1] >= 0) & (points[:, 1] < self.height)

    def _inside_frame(self, t: _Tracklet) -> bool:
        x1, y1, x2, y2 = t.box
        if x2 <= 0 or y2 <= 0 or x1 >= self.width or y1 >= self.height:
            t.keep(np.zeros(len(t.points), bool))
            return False
        return True

    def _associate(
        self, frame_number: int, gray: np.ndarray, views: list[_View], detections: list[tuple[Window, Detection]]
    ) -> dict[int, int]:
        cfg = self.config
        candidates = [Candidate(v.box, v.points) for v in views]
        found = association(candidates, detections, cfg.min_poa, cfg.iou_weight)
        pairs, shared = found.pairs, found.shared if cfg.shared_detection_no_refresh else set()
        pairs = pairs + self._fallback_pairs(views, detections, pairs)
        matched = {vi: dj for vi, dj in pairs}
        claimed = {dj: vi for vi, dj in pairs}
        for vi, dj in pairs:
            t = views[vi].tracklet
            window, det = detections[dj]
            t.score = min(t.score + det.score - cfg.min_detection_score, cfg.score_cap)
            t.last_probed = frame_number
            t.sightings += 1
            if t.score >= cfg.confirm_score:
                t.confident = True
            if not det.at_window_edge and dj not in shared and frame_number >= t.last_trusted:
                others = [detections[j][1] for j, owner in claimed.items() if owner != vi]
                self._refresh(frame_number, gray, views[vi], det, others)
        return matched

    def _fallback_pairs(
        self, views: list[_View], detections: list[tuple[Window, Detection]], pairs: list[tuple[int, int]]
    ) -> list[tuple[int, int]]:
        """Pairs of a track and a whole detection that PoA left apart: boxes overlapping by ``slid_min_iou``, then
        of those left, centres within ``slid_max_distance`` of the track's sides, then boxes the smaller of which
        lies by more than ``slid_min_inside`` inside the other.

        A track whose points slid off its animal onto the ground (points between the legs of a box without a
        mask) lags the animal: too few of its points lie in the animal's next box for PoA, and without this
        the box would start a second track on the animal. A small animal's box is gone from under its track
        after a few pixels of drift, where IoU is nil and the distance still tells it from its neighbours. And
        a small animal that turned has a box of another shape and size inside its track's: that detection may
        not start a track (it sees this track's animal, new_track_max_overlap), so unless it sights the track it
        is lost, and the track keeps its stale box until it ends.
        """
        cfg = self.config
        taken_views, taken = {vi for vi, _ in pairs}, {dj for _, dj in pairs}
        rest_views = [i for i in range(len(views)) if i not in taken_views]
        rest = [j for j, (_, det) in enumerate(detections) if j not in taken and not det.at_window_edge]
        out: list[tuple[int, int]] = []
        for pairing, limit in (
            (overlap_pairs, cfg.slid_min_iou),
            (near_pairs, cfg.slid_max_distance),
            (inside_pairs, cfg.slid_min_inside),
        ):
            found = pairing([views[i].box for i in rest_views], [detections[j][1] for j in rest], limit)
            out += [(rest_views[a], rest[b]) for a, b in found]
            paired_views, paired = {a for a, _ in found}, {b for _, b in found}
            rest_views = [i for k, i in enumerate(rest_views) if k not in paired_views]
            rest = [j for k, j in enumerate(rest) if k not in paired]
        return out

    def _refresh(
        self, frame_number: int, gray: np.ndarray, view: _View, det: Detection, others: list[Detection]
    ) -> None:
        """Point upkeep after a trusted match, then reset the anchor to the detection (on its own frame)."""
        cfg = self.config
        t, points, present = view.tracklet, view.points, view.present
        # Alpha-beta velocity: the miss between prediction and detection, spread over the frames since the last
        # trusted one, corrects LK's starting guess (repetitive stripes alias LK when it starts from zero motion).
        elapsed = frame_number - t.last_trusted
        if elapsed > 0:
            miss = _centre(det.box) - _centre(view.box)
            t.velocity = t.velocity + miss / (elapsed + cfg.velocity_gain_frames)
        t.last_trusted = frame_number
        own = det.contains(points)
        t.outside[present] = np.where(own, 0, t.outside[present] + 1)
        keep = t.outside < cfg.point_outside_probes
        for other in others:
            keep[present] &= ~other.contains(points)
        if t.coasting:
            # Coasted points are predictions, not observations: the tracklet starts over on the detection's points.
            keep[:] = False
            t.coasting = 0
        points = points[keep[present]]
        t.keep(keep)
        present = present[keep]
        # How far the points moved since the detection's frame; points born since then are taken to have moved alike.
        if present.any():
            motion = (t.points[present] - points).mean(axis=0)
        else:
            centre = _centre(det.box).reshape(1, 2)
            ground = self._camera_since(frame_number).moved(centre)[0] - centre[0]
            motion = (ground + t.velocity * (self._frame - frame_number)).astype(np.float32)
        anchors = t.points - motion
        anchors[present] = points
        t.anchor_points = anchors.astype(np.float32)
        missing = cfg.points_per_track - len(t.points)
        if missing > 0:
            extra = select_points(gray, det, missing, cfg, existing=points)
            ids = t.add_points(extra + motion, extra)
            self._carry_by_motion(t, ids, extra, frame_number)
        t.anchor_box = np.asarray(det.box, dtype=np.float64)
        t.shape = self._shape(det)
        t.class_id, t.class_name = det.class_id, det.class_name

    def _camera_since(self, frame_number: int) -> CameraMotion:
        """The camera's motion from stored frame ``frame_number`` to now."""
        motion = STILL
        for k in sorted(k for k in self._motions if k > frame_number):
            motion = motion.then(self._motions[k])
        return motion

    def _carry_by_motion(self, t: _Tracklet, ids: np.ndarray, points: np.ndarray, frame_number: int) -> None:
        """Record new points (found on ``frame_number``) in the trail up to now, moved as the other points moved."""
        reference = t.trail.get(frame_number)
        for k in range(frame_number + 1, self._frame + 1):
            if k not in t.trail:
                continue
            old_ids, old_points = t.trail[k]
            motion = np.zeros(2, np.float32)
            if reference is not None:
                common, at_ref, at_k = np.intersect1d(reference[0], old_ids, return_indices=True)
                if len(common):
                    motion = (old_points[at_k] - reference[1][at_ref]).mean(axis=0)
            t.trail[k] = (
                np.concatenate([old_ids, ids]),
                np.concatenate([old_points, points + motion]).astype(np.float32),
            )

    def _looks(self, gray: np.ndarray, det: Detection) -> Detection:
        """``det`` as the tracker uses it: a box-only one narrower than the LK window gets the mask of its
        pixels unlike the ground around it, for its points, its shape and the points it holds.

        Narrower than the window, every point's patch spans the box, ground and all, and ground points hold the
        box still (rendered nadir survey, animals 4-18 px wide, boxes alone: MOTA 0.890 to 0.928 over 60
        frames, 0.866 / 0.880 to 0.898 / 0.896 over 120 on two seeds). Wider, a point's patch lies on the coat
        or on the ground, and the box as it is did better on the real clip (zebras 60-250 px: yolox unchanged,
        yolo11n-int8 0.850 against 0.784 with the estimate).
        """
        return with_estimated_mask(gray, det, narrower_than=self.config.lk_window)

    def _shape(self, det: Detection) -> OrientedShape | None:
        return oriented_shape(det, self.config.box_rotation_min_spread_px) if self.config.box_rotation else None

    def _seed(self, det: Detection, shape: tuple[int, int]) -> tuple[np.ndarray, tuple[int, int]] | None:
        if self.config.motion_init_search_px == 0 or not self.config.lk_motion_prior:
            return None
        mask, x0, y0 = detection_mask(det, shape)
        return (mask, (x0, y0)) if mask.size else None

    def _penalise_unfound(
        self, frame_number: int, views: list[_View], windows: list[Window], matched: dict[int, int]
    ) -> None:
        if not windows:
            return
        for i, view in enumerate(views):
            if i in matched:
                continue
            if max(coverage(view.box, w) for w in windows) >= self.config.probe_min_coverage:
                view.tracklet.score -= self.config.probe_penalty
                view.tracklet.last_probed = frame_number

    def _start_tracklets(
        self,
        frame_number: int,
        gray: np.ndarray,
        views: list[_View],
        detections: list[tuple[Window, Detection]],
        matched: dict[int, int],
    ) -> None:
        cfg = self.config
        used = set(matched.values())
        boxes = [v.box for v in views]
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
        if cfg.cut_sighting_windows:
            # Matched or not: a cut view that lies mostly outside every track is an animal of its own, even when
            # it holds a neighbour's points. A view that reaches its window's centre is of an animal too big for
            # a centred window to see whole.
            self._cut_sightings += [
                det.box
                for window, det in detections
                if det.at_window_edge
                and window.kind is not WindowKind.FULL
                and not _holds_centre(det.box, window)
                and det.score >= cfg.new_track_min_score
                and not any(intersection_over_smaller(det.box, b) > cfg.new_track_max_overlap for b in boxes)
                and not any(
                    intersection_over_smaller(det.box, b) > cfg.new_track_max_overlap
                    for b in self._cut_sightings + [b for _, b in self._served]
                )
            ]
        own = {vi: detections[dj] for vi, dj in matched.items()}
        for j in order:
            _, det = detections[j]
            if det.score < cfg.new_track_min_score or det.area < cfg.new_track_min_area:
                continue
            if self._seen_already(detections[j], views, own, boxes):
                continue
            points = select_points(gray, det, cfg.points_per_track, cfg)
            if not len(points):
                continue
            score = min(det.score - cfg.min_detection_score, cfg.score_cap)
            lost = self._lost.claim(frame_number, det.box)
            tracklet = _Tracklet(
                track_id=self._next_id if lost is None else lost.track_id,
                class_id=det.class_id,
                class_name=det.class_name,
                anchor_box=np.asarray(det.box, dtype=np.float64),
                anchor_points=points.copy(),
                points=points,
                outside=np.zeros(len(points), dtype=np.int64),
                score=score if lost is None else max(score, cfg.confirm_score),
                confident=lost is not None or score >= cfg.confirm_score,
                first_frame=frame_number,
                last_probed=frame_number,
                last_trusted=frame_number,
                velocity=np.zeros(2) if lost is None else lost.velocity,
                sightings=1 if lost is None else lost.sightings + 1,
                shape=self._shape(det),
                seed=self._seed(det, gray.shape[:2]) if lost is None else None,
            )
            if lost is None:
                self._next_id += 1
            boxes.append(det.box)
            if frame_number < self._frame:
                tracklet.remember(frame_number)
                self._carry_by_flow(tracklet, frame_number)
            if len(tracklet.points):
                self._tracklets.append(tracklet)

    def _seen_already(
        self,
        view_of: tuple[Window, Detection],
        views: list[_View],
        own: dict[int, tuple[Window, Detection]],
        boxes: list[Box],
    ) -> bool:
        """Whether a detection sees an animal a tracklet (or a box started this frame) already follows.

        A track matched to a whole detection of the same window already has its animal there: the window's
        NMS has kept the other detection apart, so it is a neighbour in tight file unless it lies mostly
        inside that track's box, or inside the tracks' boxes together (one box over two tracked animals), or
        takes in the whole of a track's box (a loose box over a tracked animal and the ground beside it).
        Elsewhere an overlap with either box's most part decides.
        """
        window, det = view_of
        limit = self.config.new_track_max_overlap
        has_own = [
            i < len(views) and own.get(i) is not None and own[i][0] == window and not own[i][1].at_window_edge
            for i in range(len(boxes))
        ]
        if any(has_own) and _covered(det.box, boxes) > limit:
            return True
        contained = self.config.new_track_max_containment
        return any(
            (_covered(det.box, [box]) > limit or _covered(box, [det.box]) >= contained)
            if own_here
            else intersection_over_smaller(det.box, box) > limit
            for box, own_here in zip(boxes, has_own)
        )

    def _carry_by_flow(self, t: _Tracklet, frame_number: int) -> None:
        """Bring a tracklet born on a past frame up to now by LK over the stored frames, as advance() would have."""
        prev = self._grays[frame_number]
        for k in sorted(k for k in self._grays if k > frame_number):
            gray = self._grays[k]
            self._propagate(prev, gray, self._motions.get(k, STILL), [t])
            if not len(t.points):
                return
            t.remember(k)
            prev = gray


def _covered(box: Box, others: list[Box]) -> float:
    """Fraction of ``box``'s area inside the union of ``others``."""
    parts = [(max(o[0], box[0]), max(o[1], box[1]), min(o[2], box[2]), min(o[3], box[3])) for o in others]
    parts = [p for p in parts if p[2] > p[0] and p[3] > p[1]]
    area = (box[2] - box[0]) * (box[3] - box[1])
    if not parts or area <= 0:
        return 0.0
    # Exact: the union's area over the grid that the parts' own edges make.
    xs = sorted({v for p in parts for v in (p[0], p[2])})
    ys = sorted({v for p in parts for v in (p[1], p[3])})
    covered = sum(
        (x2 - x1) * (y2 - y1)
        for x1, x2 in zip(xs, xs[1:])
        for y1, y2 in zip(ys, ys[1:])
        if any(p[0] <= x1 and x2 <= p[2] and p[1] <= y1 and y2 <= p[3] for p in parts)
    )
    return covered / area


def _holds_centre(box: Box, window: Window) -> bool:
    cx, cy = window.x + window.width / 2.0, window.y + window.height / 2.0
    return box[0] <= cx <= box[2] and box[1] <= cy <= box[3]


def _probe_boost(t: _Tracklet, cfg: TrackerConfig) -> float:
    if not t.confident:
        return cfg.unconfirmed_probe_boost
    return cfg.single_sighting_probe_boost if t.sightings < 2 else 1.0


def _centre(box) -> np.ndarray:
    return np.array([(box[0] + box[2]) / 2.0, (box[1] + box[3]) / 2.0])


def run_detector(
    detector: Detector, frame: np.ndarray, windows: list[Window], context: FrameContext
) -> list[tuple[Window, list[Detection]]]:
    """Run ``detector`` on the planned windows of the frame ``context`` names: sliced for FULL, windowed for the rest."""
    out: list[tuple[Window, list[Detection]]] = []
    grid = [w for w in windows if w.kind is not WindowKind.FULL]
    for window in windows:
        if window.kind is WindowKind.FULL:
            out.append((window, list(detector.detect_sliced(frame, context))))
    if grid:
        out.extend(zip(grid, (list(d) for d in detector.detect_windows(frame, grid, context))))
    return out
