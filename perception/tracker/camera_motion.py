"""The camera's own motion between consecutive frames: the homography that carries the ground.

A gimbal stepping 4 degrees between two frames moves the whole image by about
250 px (1920 px over a 30 degree field). LK on a small animal follows a few
pixels from where it starts, so a track started from the animal's own last
motion stays on the ground the animal left, and its points pass the
forward-backward check there: the box then marks empty ground, geotagged tens
of metres off. Seen from 50-150 m the ground is a plane, so between two frames
it moves by a homography whatever the camera did; the tracker starts LK (and
coasts) from where that homography puts each point, plus the animal's own
motion over the ground.

The homography is fitted on a small copy of the frames: LK moves corners of
the previous frame from where the last motion puts them (from the overall
shift phase correlation finds, up to half the frame, where that fails), and
RANSAC fits their moves. Corners on the tracked animals are left out, as the
animals move on their own. A motion that moves no part of the frame by
``camera_motion_min_px`` is taken as none: the animals' own motion prior
follows a camera that slow, as it always has, and the fit's sub-pixel errors
would cost more than they gain (herd_crossing HD, hovering: IDF1 0.86 with
them against 0.93 without). A frame whose corners cannot be followed and whose
phase correlation has no peak shares no ground with the one before (a cut, a
burst of glare, or a camera that turned past its field of view between
frames): no motion carries a track across it, and LK on the ground texture
would still find one. One with too few corners to tell gives an unknown
motion, taken as none.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from perception.tracker.config import TrackerConfig
from perception.types import Box


@dataclass(frozen=True)
class CameraMotion:
    """Where the ground under a pixel of the previous frame is in this one (full-frame pixels).

    ``homography`` is None when the motion is unknown (identity is assumed); ``cut`` says the two
    frames share no ground.
    """

    homography: np.ndarray | None = None
    cut: bool = False

    def moved(self, points: np.ndarray) -> np.ndarray:
        """(K, 2) points of the previous frame carried to this one with the ground."""
        if self.homography is None or not len(points):
            return np.asarray(points, np.float32)
        carried = cv2.perspectiveTransform(np.asarray(points, np.float32).reshape(-1, 1, 2), self.homography)
        return carried.reshape(-1, 2)

    def then(self, later: "CameraMotion") -> "CameraMotion":
        """This motion followed by ``later``'s (an unknown step counts as none, a cut as a cut)."""
        cut = self.cut or later.cut
        if self.homography is None or later.homography is None:
            return CameraMotion(self.homography if later.homography is None else later.homography, cut)
        return CameraMotion(later.homography @ self.homography, cut)


STILL = CameraMotion()
# Corners spread over the whole frame (no two closer than 1/40 of its width), so a herd, a few corners
# an animal, cannot outvote the ground; any corner a hundredth as strong as the best will do.
_CORNERS_ACROSS = 40.0
_CORNER_QUALITY = 0.01
# Shrunk-frame pixels around an animal's box where no corner is taken: its LK window would see the animal.
_ANIMAL_MARGIN_PX = 5


class CameraMotionEstimator:
    """Feeds on each frame's grey image and returns the camera's motion since the frame before."""

    def __init__(self, frame_size: tuple[int, int], config: TrackerConfig) -> None:
        width, height = frame_size
        self.config = config
        self.scale = width / min(config.camera_motion_width_px, width)
        self.small_size = (max(int(round(width / self.scale)), 1), max(int(round(height / self.scale)), 1))
        self._window = cv2.createHanningWindow(self.small_size, cv2.CV_32F)
        self._previous: np.ndarray | None = None
        self._last_shift = np.zeros(2, np.float32)  # the last motion at the shrunk frame's centre
        # Full-frame pixels from small-copy pixels and back: H_full = S H_small S^-1.
        self._up = np.diag([self.scale, self.scale, 1.0])
        self._down = np.diag([1.0 / self.scale, 1.0 / self.scale, 1.0])
        # The frame's corners and centre: a homography moves some of them farthest.
        self._outline = np.array(
            [[0, 0], [width, 0], [0, height], [width, height], [width / 2, height / 2]], np.float32
        )

    def update(self, gray: np.ndarray, animals: Sequence[Box] = ()) -> CameraMotion:
        """The motion since the previous frame; ``animals`` are the boxes of the animals tracked on that frame."""
        small = cv2.resize(gray, self.small_size, interpolation=cv2.INTER_AREA)
        previous, self._previous = self._previous, small
        if previous is None:
            return STILL
        return self._estimate(previous, small, animals)

    def _estimate(self, previous: np.ndarray, small: np.ndarray, animals: Sequence[Box]) -> CameraMotion:
        cfg = self.config
        spacing = max(self.small_size) / _CORNERS_ACROSS
        corners = cv2.goodFeaturesToTrack(
            previous, cfg.camera_motion_corners, _CORNER_QUALITY, spacing, mask=self._ground_mask(animals)
        )
        if corners is None or len(corners) < cfg.camera_motion_min_inliers:
            return STILL
        start = corners.reshape(-1, 2).astype(np.float32)
        # The last motion is the best first guess; the phase correlation (a few ms) only where it fails.
        homography = self._fit(previous, small, start, self._last_shift)
        if homography is None:
            (dx, dy), response = cv2.phaseCorrelate(previous.astype(np.float32), small.astype(np.float32), self._window)
            homography = self._fit(previous, small, start, np.array([dx, dy], np.float32))
            if homography is None:
                self._last_shift = np.zeros(2, np.float32)
                return CameraMotion(cut=response < cfg.camera_motion_cut_response)
        motion = CameraMotion(self._up @ homography @ self._down)
        centre = np.float32([[self.small_size[0] / 2, self.small_size[1] / 2]])
        self._last_shift = cv2.perspectiveTransform(centre.reshape(-1, 1, 2), homography).reshape(2) - centre[0]
        if np.abs(motion.moved(self._outline) - self._outline).max() < cfg.camera_motion_min_px:
            return STILL
        return motion

    def _fit(self, previous: np.ndarray, small: np.ndarray, start: np.ndarray, shift: np.ndarray) -> np.ndarray | None:
        """The shrunk frames' homography, LK started ``shift`` away; None unless enough corners agree on it."""
        cfg = self.config
        params = {
            "winSize": (cfg.lk_window, cfg.lk_window),
            "maxLevel": cfg.lk_max_level,
            "flags": cv2.OPTFLOW_USE_INITIAL_FLOW,
        }
        moved, status, _ = cv2.calcOpticalFlowPyrLK(previous, small, start, start + shift, **params)
        back, back_status, _ = cv2.calcOpticalFlowPyrLK(small, previous, moved, moved - shift, **params)
        followed = (
            (status.ravel() == 1)
            & (back_status.ravel() == 1)
            & (np.linalg.norm(back - start, axis=1) <= cfg.camera_motion_fit_px)
        )
        if followed.sum() < cfg.camera_motion_min_inliers:
            return None
        homography, inliers = cv2.findHomography(start[followed], moved[followed], cv2.RANSAC, cfg.camera_motion_fit_px)
        if homography is None or int(inliers.sum()) < cfg.camera_motion_min_inliers:
            return None
        return homography

    def _ground_mask(self, animals: Sequence[Box]) -> np.ndarray | None:
        if not len(animals):
            return None
        mask = np.full(self.small_size[::-1], 255, np.uint8)
        margin = _ANIMAL_MARGIN_PX
        for x1, y1, x2, y2 in animals:
            corner1 = (int(x1 / self.scale) - margin, int(y1 / self.scale) - margin)
            corner2 = (int(np.ceil(x2 / self.scale)) + margin, int(np.ceil(y2 / self.scale)) + margin)
            cv2.rectangle(mask, corner1, corner2, 0, -1)
        return mask
