"""Checks of the companion computer itself: configuration, signing key, model, camera, disk and clock.

The camera is read through :mod:`autonomy.preflight.camera`, which also checks its size against the config.
"""

from __future__ import annotations

import ipaddress
import math
import shutil
import time
from datetime import datetime, timezone
from pathlib import Path
from urllib.parse import urlsplit

import numpy as np

from perception.configuration import ConfigError
from perception.detector import load_detector
from perception.types import Window

from autonomy.config import AppConfig, load_config
from autonomy.mission.profile import MissionProfile, load_profile
from autonomy.preflight.camera import CameraProbe, probe_camera
from autonomy.preflight.result import CheckResult
from autonomy.security import SigningKeyError, load_signing_key

# The newest source file's modification time stands for the build date: a clock earlier than the software
# running on it has been reset (a flat RTC battery) and would stamp every output wrongly.
_PACKAGE_ROOT = Path(__file__).resolve().parents[1]
_MAX_STEP_MISMATCH_S = 0.5
_LOCAL_SCHEMES = ("serial", "serial_flowcontrol", "raw")  # a port on this computer, or bytes the app passes in


def check_config(
    path: Path | str, config: AppConfig | None = None
) -> tuple[CheckResult, AppConfig | None, MissionProfile | None]:
    """Load the configuration (or take ``config``, ``path`` loaded with overrides) and its mission profile.

    FAIL names the file and key at fault.
    """
    try:
        config = config or load_config(path)
        profile = load_profile(config.app.profile)
    except (ConfigError, OSError) as exc:
        return CheckResult.failed("config", str(exc)), None, None
    return (
        CheckResult.passed("config", f"{path}; mission profile {profile.name} ({config.app.profile})"),
        config,
        profile,
    )


def check_signing(config: AppConfig) -> CheckResult:
    """The signing key when signing is on; when it is off, FAIL a link other hosts can reach.

    An unsigned link on loopback or a serial port is only as open as the companion computer itself (WARN);
    one on a network address lets anyone who reaches it command the vehicle, unless the operator says so.
    """
    security = config.security
    url = config.app.mavlink_url
    if not security.signing:
        unsigned = f"MAVLink signing is off: the vehicle accepts unsigned commands on {url}"
        if not link_reachable_from_network(url):
            return CheckResult.warned("signing", unsigned)
        if security.allow_unsigned_remote:
            return CheckResult.warned("signing", f"{unsigned}, a network address (security.allow_unsigned_remote)")
        return CheckResult.failed(
            "signing",
            f"{unsigned}, a network address: anyone who reaches it can command the vehicle; turn on "
            f"security.signing, use a serial link or loopback behind mavlink-router, or set "
            f"security.allow_unsigned_remote: true",
        )
    try:
        load_signing_key(security.key_file)
    except SigningKeyError as exc:
        return CheckResult.failed("signing", str(exc))
    return CheckResult.passed("signing", f"MAVLink 2 signing on, key {security.key_file}, link id {security.link_id}")


def link_reachable_from_network(url: str) -> bool:
    """Whether a MAVSDK connection URL talks over a network address other than loopback.

    Serial and raw links are local. A udpin/tcpin link listens on its host (empty: every interface), a udpout/tcpout
    link talks to its host; host names other than localhost count as reachable, since they may resolve anywhere.
    """
    scheme, _, _ = url.partition("://")  # urlsplit would not take serial_flowcontrol's underscore as a scheme
    if scheme in _LOCAL_SCHEMES:
        return False
    host = urlsplit(url).hostname or ""
    if host == "localhost":
        return False
    try:
        return not ipaddress.ip_address(host).is_loopback
    except ValueError:
        return True


def check_model(config: AppConfig) -> CheckResult:
    """Load the detector and time one window after a warm-up run."""
    detector_config = config.detector
    if not detector_config.model:
        return CheckResult.failed("model", "no model configured (detector.model is empty)")
    try:
        detector = load_detector(detector_config)
    except (ValueError, OSError) as exc:  # the detector's errors and the OS's both name the file
        return CheckResult.failed("model", f"cannot load the model: {exc}")
    size = detector_config.slice_size
    frame = np.full((size, size, 3), 114, dtype=np.uint8)
    window = [Window(0, 0, size, size)]
    try:
        detector.detect_windows(frame, window)
        started = time.perf_counter()
        detector.detect_windows(frame, window)
        elapsed_ms = (time.perf_counter() - started) * 1000.0
    except Exception as exc:  # onnxruntime raises its own error classes for a model that loads but cannot run
        return CheckResult.failed("model", f"{Path(detector_config.model).name} loads but inference fails: {exc}")
    reason = (
        f"{Path(detector_config.model).name} ({detector.family}) on {detector.provider}: "
        f"{elapsed_ms:.1f} ms per {size}x{size} window"
    )
    if elapsed_ms > config.preflight.max_inference_ms:
        return CheckResult.warned("model", f"{reason}, slower than {config.preflight.max_inference_ms:.0f} ms")
    return CheckResult.passed("model", reason)


def check_camera(config: AppConfig, probe: CameraProbe | None = None) -> CheckResult:
    """Open the camera source and read one frame for its real resolution (``probe``: that frame, read already)."""
    probe = probe or probe_camera(config.app.source, config.preflight.camera_timeout_s)
    if probe.problem is not None:
        return CheckResult.failed("camera", probe.problem)
    return CheckResult.passed("camera", f"{probe.source}: {probe.width}x{probe.height} at {probe.fps:.1f} fps")


def planned_mission_s(config: AppConfig, profile: MissionProfile) -> float:
    return config.preflight.planned_mission_s or profile.max_duration_s


def required_disk_bytes(config: AppConfig, profile: MissionProfile) -> int:
    preflight = config.preflight
    return int(planned_mission_s(config, profile) * preflight.output_mb_per_s * 1e6 * preflight.disk_margin)


def check_disk(config: AppConfig, profile: MissionProfile) -> CheckResult:
    """Free space where run folders go against the planned mission at the configured output rate."""
    folder = Path(config.app.run_dir).resolve()
    existing = next(p for p in (folder, *folder.parents) if p.exists())
    free = shutil.disk_usage(existing).free
    needed = required_disk_bytes(config, profile)
    plan = (
        f"{planned_mission_s(config, profile):.0f} s at {config.preflight.output_mb_per_s:g} MB/s "
        f"x{config.preflight.disk_margin:g}"
    )
    reason = f"{_gb(free)} free at {existing}, {plan} needs {_gb(needed)}"
    if free < needed:
        return CheckResult.failed("disk", f"too little disk: {reason}")
    return CheckResult.passed("disk", reason)


def check_clock(gps_unix_s: float | None, max_skew_s: float, build_time_s: float | None = None) -> CheckResult:
    """The system clock: after the build date, stepping with the monotonic clock, and agreeing with GPS time."""
    build = _build_time_s() if build_time_s is None else build_time_s
    wall_before, mono_before = time.time(), time.monotonic()
    time.sleep(0.05)
    wall_after, mono_after = time.time(), time.monotonic()
    if wall_before < build:
        return CheckResult.failed(
            "clock", f"system clock {_iso(wall_before)} is before this software's build {_iso(build)}; set the time"
        )
    if not mono_after > mono_before:
        return CheckResult.failed("clock", "the monotonic clock did not advance")
    step_mismatch = abs((wall_after - wall_before) - (mono_after - mono_before))
    if step_mismatch > _MAX_STEP_MISMATCH_S:
        return CheckResult.failed("clock", f"system clock jumped {step_mismatch:.1f} s against the monotonic clock")
    if gps_unix_s is None or not math.isfinite(gps_unix_s):
        return CheckResult.warned("clock", f"system clock {_iso(wall_after)}; no GPS time to compare it with")
    skew = wall_after - gps_unix_s
    if abs(skew) > max_skew_s:
        return CheckResult.failed(
            "clock", f"system clock differs from GPS time by {skew:+.1f} s (limit {max_skew_s:g} s); sync it"
        )
    return CheckResult.passed("clock", f"system clock {_iso(wall_after)}, {skew:+.2f} s from GPS time")


def _build_time_s() -> float:
    return max(path.stat().st_mtime for path in _PACKAGE_ROOT.rglob("*.py"))


def _iso(seconds: float) -> str:
    return datetime.fromtimestamp(seconds, timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def _gb(size: float) -> str:
    return f"{size / 1e9:.1f} GB"
