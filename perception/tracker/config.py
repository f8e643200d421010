"""Tracker settings; every constant of the method is a value here.

The confidence defaults were tuned on the synthetic ``herd_crossing`` scene
(4K, 300 frames, sim-gt with 10% misses, 2% false positives, 3 px jitter)
and checked on the 21 real WildLive frames. A detection adds
``score - min_detection_score`` to its tracklet. With the defaults one
detection at 0.55 or better (0.30 + 0.25) confirms a tracklet at once, so the
initial sliced scan confirms clear animals in frame 1; weaker ones need a
second sighting, which the scheduler seeks first. A probe that misses costs
``probe_penalty``; as the score is capped at ``score_cap``, a confirmed animal
that stops being detected ends after at most
``(score_cap - end_score) / probe_penalty`` (= 6) missed probes, while a
false positive at 0.3-0.5 ends after one or two.

Scheduling (see perception.tracker.windows): every grid window is visited at
least once every K frames, K = 40 at 4K with one window per frame and 24 at
HD with one every other frame (the defaults), K = 1 from 24 (4K) or 6 (HD)
windows per frame, which scan the full frame every frame.
"""

from __future__ import annotations

from pydantic import Field, model_validator

from perception.configuration import StrictModel


class TrackerConfig(StrictModel):
    points_per_track: int = Field(5, ge=1, le=100, description="Harris corners per animal (N)")
    point_mask_erosion_px: int = Field(
        5,
        ge=0,
        le=50,
        description="points are taken inside the mask eroded by this many pixels, or by a quarter of the animal's "
        "width where that is less (1 px on a zebra 5 px wide)",
    )
    harris_block_size: int = Field(3, ge=2, le=15, description="Harris neighbourhood size in pixels")
    harris_k: float = Field(0.04, gt=0.0, le=0.25, description="Harris detector free parameter k")
    harris_quality: float = Field(
        0.01, ge=0.0, lt=1.0, description="minimum corner response as a fraction of the strongest in the mask"
    )
    point_min_distance_px: float = Field(
        3.0, ge=0.0, le=100.0, description="minimum spacing between the points of one animal"
    )
    lk_max_level: int = Field(5, ge=0, le=8, description="pyramidal LK maximum level")
    lk_window: int = Field(
        21,
        ge=5,
        le=101,
        description="LK window size in pixels; with lk_fit_levels an animal narrower than it gets a window across it "
        "plus a pixel each side (7 px for a zebra 5 px wide), as a window of mostly ground holds the points still",
    )
    lk_max_iterations: int = Field(
        10,
        ge=1,
        le=1000,
        description="LK iterations per pyramid level; started from the motion prior LK needs few, and more let it "
        "wander along the stripes (synthetic herd, 4K and HD: MOTA and IDF1 no lower than at 30)",
    )
    lk_epsilon: float = Field(0.01, gt=0.0, le=10.0, description="LK convergence threshold in pixels")
    lk_fb_max_error_px: float = Field(
        1.0, gt=0.0, le=100.0, description="reject a point whose forward-backward LK error exceeds this"
    )
    lk_fit_levels: bool = Field(
        True,
        description="use only pyramid levels at which the LK window still fits inside the animal, and shrink the "
        "window to an animal narrower than it (false: lk_window and lk_max_level for every animal, as in the paper)",
    )
    motion_init_search_px: int = Field(
        24,
        ge=0,
        le=512,
        description="a new tracklet's first motion is found by matching its masked appearance this far (0 = off)",
    )
    lk_max_deviation_px: float = Field(
        4.0,
        gt=0.0,
        le=1000.0,
        description="reject a point whose motion differs from its animal's median motion by more",
    )
    lk_motion_prior: bool = Field(True, description="start LK from each animal's last motion instead of zero")
    velocity_gain_frames: float = Field(
        8.0,
        ge=0.0,
        le=1000.0,
        description="a trusted re-detection d frames after the last corrects the motion prior by d/(d + this) of its miss",
    )
    velocity_lk_weight: float = Field(
        0.5,
        ge=0.0,
        le=1.0,
        description="weight of each frame's LK median motion in the motion prior (0 = detections only) for an "
        "animal at least twice lk_window wide, falling to 0 at lk_window wide and below: a window fitted to a "
        "small animal measures the ground at its edges (sim-gt detections, nadir scene, 4-18 px wide: MOTA 0.849 to "
        "0.899 at 1 window; herd_crossing 4K unchanged, HD 20 px wide 0.900 to 0.931 synchronous; the real clip's "
        "zebras, wider than 42 px, unchanged)",
    )
    lk_use_crops: bool = Field(True, description="run LK on crops around the tracks instead of the whole frame")
    lk_crop_margin_px: int = Field(
        128, ge=16, le=2048, description="crop margin around a track's points; bounds the motion LK can follow"
    )
    max_coast_frames: int = Field(
        20,
        ge=0,
        le=1000,
        description="frames a tracklet whose points LK lost all at once moves on its motion prior, waiting for a "
        "re-detection to give it new points (0 = it ends at once)",
    )
    coast_velocity_decay: float = Field(
        0.8,
        ge=0.0,
        le=1.0,
        description="a coasting tracklet's own motion shrinks by this factor every frame: an animal LK loses has as "
        "often stopped (a walker that turns to graze) as walked on, and a prediction that walks on leaves it behind",
    )
    camera_motion: bool = Field(
        True,
        description="start LK (and coast) from where the ground under each point moved between the frames, found "
        "on the whole image, plus the animal's own motion over the ground; false starts from the animal's last image "
        "motion, which a camera that turns between frames (a gimbal step of 4 degrees: 250 px at HD) leaves behind",
    )
    camera_motion_width_px: int = Field(
        480, ge=64, le=3840, description="the camera's motion is found on copies of the frames shrunk to this width"
    )
    camera_motion_corners: int = Field(
        100, ge=8, le=2000, description="corners followed across the shrunk frames to fit the camera's motion"
    )
    camera_motion_fit_px: float = Field(
        1.0,
        gt=0.0,
        le=20.0,
        description="a corner whose forward-backward LK error or homography residual exceeds this (shrunk-frame "
        "pixels) is left out of the camera's motion",
    )
    camera_motion_min_inliers: int = Field(
        20, ge=4, le=2000, description="fewest corners that must agree on the camera's motion for it to be used"
    )
    camera_motion_min_px: float = Field(
        2.0,
        ge=0.0,
        le=1000.0,
        description="a camera motion that moves no part of the frame this far is taken as none: the animals' own "
        "motion prior follows a camera that slow, and the fit's sub-pixel errors would cost more than they gain",
    )
    camera_motion_cut_response: float = Field(
        0.1,
        ge=0.0,
        le=1.0,
        description="a frame whose corners cannot be followed and whose phase-correlation peak against the frame "
        "before is below this shares no ground with it (a cut, glare, a turn past the field of view): every "
        "tracklet coasts (static ground gives about 1, real drone video 0.95, frames 20 degrees of gimbal apart 0.03)",
    )
    box_rotation: bool = Field(
        True,
        description="turn a tracklet's box with its points' rotation since the anchor, using the mask's oriented "
        "rectangle (a turning animal changes its box's shape); false moves the box only, as in the paper",
    )
    box_rotation_min_spread_px: float = Field(
        8.0,
        ge=0.0,
        le=1000.0,
        description="points closer than this (RMS distance from their centroid) give no rotation: its angle would be noise",
    )
    windows_per_frame: float | None = Field(
        None,
        gt=0.0,
        le=64.0,
        description="re-detection windows per frame, on average (24 = full 4K frame): a detection job standing for "
        "several frames carries theirs; empty: 0.5 for frames from HD's pixels up to below 4K's, 1 otherwise (see "
        "perception.tracker.windows.default_windows_per_frame)",
    )
    window_size: int = Field(640, ge=64, le=4096, description="re-detection window size in pixels")
    border_slots: int = Field(2, ge=0, le=32, description="border windows in each round-robin cycle of the scheduler")
    track_slots: int = Field(
        2, ge=0, le=32, description="track-centred windows in each round-robin cycle of the scheduler"
    )
    interior_slots: int = Field(
        1, ge=0, le=32, description="interior windows in each round-robin cycle of the scheduler"
    )
    unconfirmed_probe_boost: float = Field(
        4.0,
        ge=1.0,
        le=100.0,
        description="unconfirmed tracklets wait this many times less for a track window",
    )
    single_sighting_probe_boost: float = Field(
        2.0,
        ge=1.0,
        le=100.0,
        description="confident tracklets seen only once (a strong false positive confirms itself) wait this many "
        "times less for a track window",
    )
    probe_min_coverage: float = Field(
        0.5, gt=0.0, le=1.0, description="a track counts as probed when this fraction of its box lies in a window"
    )
    reinit_interval: int = Field(
        0, ge=0, le=100_000, description="re-run the full-frame sliced scan every this many frames (0 = only frame 1)"
    )
    min_poa: float = Field(0.5, ge=0.0, le=1.0, description="minimum point-over-area for a track-detection match")
    iou_weight: float = Field(0.5, ge=0.0, le=10.0, description="match score is PoA + this weight x IoU")
    min_detection_score: float = Field(
        0.3, ge=0.0, le=1.0, description="c_min: a detection adds (score - c_min) to its tracklet's confidence"
    )
    probe_penalty: float = Field(
        0.25, ge=0.0, le=10.0, description="confidence lost when a tracklet's region is probed and it is not found"
    )
    confirm_score: float = Field(
        0.25, ge=-10.0, le=10.0, description="theta_confirm: a tracklet is confident once its score reaches this"
    )
    end_score: float = Field(
        -0.3, ge=-10.0, le=10.0, description="theta_end: a tracklet ends when its score drops below this"
    )
    score_cap: float = Field(
        1.2, ge=0.0, le=100.0, description="upper bound of the confidence score, so lost animals end in bounded time"
    )
    new_track_min_score: float = Field(
        0.2, ge=0.0, le=1.0, description="an unmatched detection starts a tracklet from this confidence"
    )
    new_track_min_area: float = Field(
        16.0,
        ge=0.0,
        le=1e7,
        description="an unmatched detection starts a tracklet from this box area (px^2): 4 x 4 px, as a zebra seen "
        "straight down from 400 m at 4K is 5 x 15 px; false detections end through the score, not their size",
    )
    new_track_max_overlap: float = Field(
        0.5,
        ge=0.0,
        le=1.0,
        description="a new box overlapping a track's box by more than this (intersection over the smaller box) sees that animal; when the track has its own whole detection in the same window, only the new box's "
        "share inside the track's box counts (a neighbour in tight file)",
    )
    new_track_max_containment: float = Field(
        0.9,
        gt=0.0,
        le=1.0,
        description="a new box that takes in this much of a track's box sees that animal, even when the track has its "
        "own detection in the same window (a loose box over it and the ground beside; a neighbour in tight file "
        "overlaps the track's box only in part)",
    )
    shared_detection_no_refresh: bool = Field(
        True,
        description="a detection holding the points of two or more tracks (one box over animals in tight file) "
        "sights the track it matches but does not reset its box, shape or points",
    )
    slid_min_iou: float = Field(
        0.3,
        gt=0.0,
        le=1.0,
        description="a track and a whole detection that point-over-area leaves unmatched are matched when their "
        "boxes overlap by this IoU (1 = PoA alone, as in the paper)",
    )
    slid_max_distance: float = Field(
        1.0,
        ge=0.0,
        le=10.0,
        description="a track and a whole detection that neither point-over-area nor slid_min_iou match are matched "
        "when their centres are at most this many of the track box's mean sides apart and their areas within a "
        "factor of two (0 = off): a small animal walks out from under a track drifting with the ground (rendered "
        "nadir survey, 4-18 px wide, boxes alone, 120 frames, 3 seeds: MOTA 0.923 / 0.910 / 0.886 to 0.946 / 0.927 "
        "/ 0.912; the real clip unchanged for every model)",
    )
    slid_min_inside: float = Field(
        0.5,
        gt=0.0,
        le=1.0,
        description="a track and a whole detection that neither point-over-area, slid_min_iou nor slid_max_distance "
        "match are matched when the smaller of their boxes lies inside the other by more than this (intersection over "
        "the smaller box; 1 = off): a small animal that turned has a box of another shape inside its track's, which "
        "above new_track_max_overlap may not start a track either (rendered nadir survey from boxes alone, 120 "
        "frames, seed 2: MOTA 0.912 to 0.929, id switches 7 to 3; the real clip unchanged for every model)",
    )
    reid_frames: int = Field(
        25,
        ge=0,
        le=100_000,
        description="a confirmed tracklet that ends is remembered this many frames, its box carried by the camera's "
        "motion and its own, and a new detection over that prediction takes its id back (0 = every new "
        "detection starts a new id)",
    )
    reid_max_distance: float = Field(
        1.0,
        gt=0.0,
        le=10.0,
        description="a new detection takes a lost track's id when their centres are at most this many mean box "
        "sides apart and their areas within a factor of two",
    )
    cut_sighting_windows: bool = Field(
        True,
        description="an animal seen only cut by a re-detection window's edge, outside every track, gets a window "
        "centred on it next time, beside the scheduled ones, so that it is seen whole and starts a tracklet (a grid "
        "boundary may cut it in every grid window)",
    )
    point_outside_probes: int = Field(
        2, ge=1, le=100, description="M: a point outside its own mask for this many matches in a row is dropped"
    )
    max_detection_lag_frames: int = Field(
        8,
        ge=0,
        le=120,
        description="detections may be applied this many frames after the frame they were computed on (threaded pipeline)",
    )
    blank_frame_std: float = Field(
        1.0, ge=0.0, le=255.0, description="a frame whose grey-level spread is below this is skipped as blank"
    )

    @model_validator(mode="after")
    def _consistent(self) -> "TrackerConfig":
        if self.end_score >= self.confirm_score:
            raise ValueError(f"end_score ({self.end_score}) must be below confirm_score ({self.confirm_score})")
        if self.border_slots + self.track_slots + self.interior_slots == 0:
            raise ValueError("border_slots, track_slots and interior_slots cannot all be 0")
        if self.lk_window % 2 == 0:
            raise ValueError(f"lk_window must be odd, got {self.lk_window}")
        return self
