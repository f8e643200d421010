"""Pipeline settings: synchronous or threaded detection, and how detections are timed."""

from __future__ import annotations

from pydantic import Field

from perception.configuration import StrictModel


class PipelineConfig(StrictModel):
    threaded: bool = Field(
        True, description="decode, detection and tracking in their own threads (false: one loop, detection inline)"
    )
    deterministic: bool = Field(
        True,
        description="threaded: detect on every detect_every_frames-th frame and apply each result exactly "
        "detection_lag_frames later, so tracks do not depend on machine load (free-running, on a loaded CI "
        "machine, fell 0.011 MOTA below --sync on the real clip); false: detect whenever the detector is "
        "free, apply when ready",
    )
    detection_lag_frames: int = Field(
        0,
        ge=0,
        le=120,
        description="deterministic mode: frames between a detection's frame and the frame it is applied on (0: "
        "LK runs beside the detector, and the frame waits for it: 4K 22.3 against 22.8 fps at 1, HD 39.8 against "
        "40.8; the rendered nadir survey over 120 frames, 3 seeds, MOTA 0.927 / 0.927 / 0.896 against 0.885 / 0.883 "
        "/ 0.882 at 1; oblique_herd HD with the real model the other way, 0.772 against 0.812)",
    )
    detect_every_frames: int | None = Field(
        None,
        ge=1,
        le=1000,
        description="deterministic mode: detect on every n-th frame, each job carrying the windows of the n frames; a "
        "frame planned no windows sends no job and is applied empty. Empty: every 1/rate-th frame where that is a "
        "whole number above 1 (HD's half window: every other frame), every frame otherwise, so the tracks are the "
        "synchronous loop's at any rate (4K side by side 21.5 fps against 20.1 for a job every other frame with two "
        "windows; the rendered nadir survey at one window, MOTA 0.936 against 0.933, over 120 frames and 3 seeds "
        "0.924 / 0.934 / 0.922 against 0.927 / 0.927 / 0.896)",
    )
    max_frames_per_detection: int = Field(
        2,
        ge=1,
        le=120,
        description="free-running: wait for the detector once its job is this many frames old; 1 detects every frame "
        "and applies it on its own frame before the next is planned, with decoding and LK beside detection; "
        "2 with min_frames_per_detection 2 detects on every other frame (3 let HD fall to one in 2.9)",
    )
    min_frames_per_detection: int = Field(
        2,
        ge=1,
        le=120,
        description="free-running: start a detection job at most every this many frames, even when the detector "
        "is idle, leaving the cores to decoding and LK in between (1 = whenever idle; with 3 decoder threads, 2 gave "
        "4K 28 fps against 27 at 1 here, and on the real clip the same MOTA and IDF1 within 0.01 as --sync)",
    )
    decode_thread: bool = Field(
        False,
        description="threaded: decode in a thread of its own (false: in the tracking thread, beside the decoder's own threads)",
    )
    prefetch_frames: int = Field(1, ge=1, le=64, description="decoded frames buffered ahead of tracking")
    decoder_threads: int = Field(
        3,
        ge=0,
        le=16,
        description="video decoder frame threads (0 = PyAV's default); 3 keeps the 2 cores busy while the "
        "tracking thread waits (4K: 27 fps against 24 with 2)",
    )
