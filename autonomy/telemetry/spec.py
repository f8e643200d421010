"""The telemetry a replay flies with, opened from its SPEC (``wildlive replay --telemetry SPEC``).

A SPEC is ``synthetic:key=value,...`` (see :mod:`autonomy.telemetry.spec_synthetic`), a ``.tlog``, a
``.ulg``, or a rendered scene's ``telemetry.jsonl`` (any ``.jsonl`` in that format) or the folder holding it. Anything else, and a file
that is missing or unreadable, is a one-line ConfigError naming the SPEC.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, Protocol

from perception.camera import CameraConfig
from perception.configuration import ConfigError

from autonomy.telemetry.spec_synthetic import SYNTHETIC_PREFIX, SpecTelemetry, parse_synthetic_spec
from autonomy.telemetry.synthetic import SyntheticTelemetry
from autonomy.telemetry.tlog import NadirCamera, TlogReplay
from autonomy.telemetry.ulog import UlogReplay
from autonomy.types import VehicleState

TelemetryKind = Literal["synthetic", "tlog", "ulog", "scene"]
SCENE_TELEMETRY = "telemetry.jsonl"
SCENE_TRUTH = "animals.csv"
ACCEPTED = (
    f"synthetic:lat=…,lon=…,alt=…,heading=…,pitch=…, a .tlog, a .ulg, or a scene's {SCENE_TELEMETRY} or its folder"
)


class TimedTelemetry(Protocol):
    def state_at(self, time_s: float) -> VehicleState: ...


@dataclass(frozen=True)
class ReplayTelemetry:
    """An opened SPEC.

    ``start_s``/``end_s`` is the recording's span (None for synthetic telemetry, which answers any time);
    ``hfov_deg`` the SPEC's override of ``camera.hfov_deg``; ``scene_dir`` a rendered scene's folder when it
    holds ``animals.csv``, the truth to score geotags against.
    """

    kind: TelemetryKind
    source: TimedTelemetry
    start_s: float | None = None
    end_s: float | None = None
    hfov_deg: float | None = None
    scene_dir: Path | None = None


def open_telemetry(spec: str, camera: CameraConfig | None = None) -> ReplayTelemetry:
    """Open ``spec``. Logs carry no gimbal messages: their camera is put at ``camera``'s mount angles
    (``camera.mount_pitch_deg``/``mount_yaw_deg``; straight down without a camera)."""
    if spec.startswith(SYNTHETIC_PREFIX):
        settings = parse_synthetic_spec(spec)
        return ReplayTelemetry("synthetic", SpecTelemetry(settings), hfov_deg=settings.hfov)
    path = Path(spec)
    if not path.exists():
        raise ConfigError(f"telemetry {spec}: no such file or folder (expected {ACCEPTED})")
    mount = NadirCamera() if camera is None else NadirCamera(camera.mount_pitch_deg, camera.mount_yaw_deg)
    scene = path if path.is_dir() else path.parent
    if path.is_dir() and not (path / SCENE_TELEMETRY).is_file():
        raise ConfigError(f"telemetry {spec}: a folder without {SCENE_TELEMETRY} (expected {ACCEPTED})")
    try:
        if path.is_dir() or path.suffix.lower() == ".jsonl":
            truth = scene if (scene / SCENE_TRUTH).is_file() else None
            telemetry = SyntheticTelemetry(path)
            return dataclasses.replace(_recorded("scene", telemetry, truth), hfov_deg=_rendered_hfov(telemetry.path))
        if path.suffix.lower() == ".tlog":
            return _recorded("tlog", TlogReplay(path, mount))
        if path.suffix.lower() == ".ulg":
            return _recorded("ulog", UlogReplay(path, mount))
    except (ValueError, OSError) as exc:  # the readers' errors name the file
        raise ConfigError(f"telemetry {spec}: {' '.join(str(exc).split())}") from None
    raise ConfigError(f"telemetry {spec}: not a telemetry SPEC (expected {ACCEPTED})")


def _rendered_hfov(path: Path) -> float | None:
    """The field of view the scene was rendered with (its first record's ``camera``), if it says."""
    with path.open(encoding="utf-8") as lines:
        first = json.loads(next(lines, "{}") or "{}")
    hfov = first.get("camera", {}).get("hfov_deg") if isinstance(first.get("camera"), dict) else None
    return float(hfov) if isinstance(hfov, (int, float)) and not isinstance(hfov, bool) else None


def _recorded(
    kind: TelemetryKind, source: TlogReplay | UlogReplay | SyntheticTelemetry, scene_dir: Path | None = None
) -> ReplayTelemetry:
    history = source.history
    return ReplayTelemetry(kind, source, history.start_s, history.end_s, scene_dir=scene_dir)
