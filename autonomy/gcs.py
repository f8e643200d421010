"""What the ground station operator sees: the followed target's position and the confirmed counts.

CAMERA_TRACKING_GEO_STATUS carries the followed animal, or the centroid of
the followed herd, so QGroundControl can draw it on the map; STATUSTEXT lines
("WL zebra 12, giraffe 2") repeat the confirmed counts per species every few
seconds. :class:`GcsPublisher` decides when each is due and hands pymavlink
messages to a sender: :class:`ProxySender` (signed, through the app's
SigningProxy) or :class:`MavsdkDirectSender` (MAVSDK's MavlinkDirect plugin,
unsigned), both of which reach the autopilot, which routes them to the GCS.
"""

from __future__ import annotations

import asyncio
import json
import logging
import math
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync, MavlinkMessage
from pydantic import Field
from pymavlink.dialects.v20 import common as mavlink

from perception.configuration import StrictModel

from autonomy.geo import LocalFrame
from autonomy.types import GeoTrack, VehicleState

log = logging.getLogger(__name__)

STATUSTEXT_MAX_CHARS = 50
_MOVING_MPS = 0.3  # below this a heading means nothing


class GcsConfig(StrictModel):
    enabled: bool = Field(True, description="send tracking status and counts to the ground station")
    tracking_interval_s: float = Field(
        1.0, ge=0.05, le=60.0, description="CAMERA_TRACKING_GEO_STATUS period while a target is followed"
    )
    counts_interval_s: float = Field(10.0, ge=1.0, le=600.0, description="STATUSTEXT period of the confirmed counts")
    counts_prefix: str = Field("WL", min_length=1, max_length=8, description="first word of every counts STATUSTEXT")
    component_id: int = Field(
        191, ge=1, le=255, description="MAVLink component id the messages come from (191: onboard computer)"
    )


@dataclass(frozen=True)
class TrackedTarget:
    """The followed animal or herd centroid as CAMERA_TRACKING_GEO_STATUS describes it (NaN: unknown)."""

    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    horizontal_accuracy_m: float
    vel_north_mps: float
    vel_east_mps: float
    velocity_accuracy_mps: float
    heading_rad: float
    distance_m: float = math.nan
    members: int = 1


def followed_target(tracks: Sequence[GeoTrack], vehicle: VehicleState | None = None) -> TrackedTarget | None:
    """The centroid of ``tracks`` (one animal or a herd), or None for none.

    The horizontal accuracy is the largest member error plus how far the
    farthest member lies from the centroid, so the reported circle holds
    every animal followed. Velocity is the mean member velocity; its accuracy
    the spread of member velocities about it.
    """
    if not tracks:
        return None
    frame = LocalFrame(tracks[0].lat_deg, tracks[0].lon_deg, tracks[0].alt_amsl_m)
    ned = frame.to_ned_many(
        np.array([t.lat_deg for t in tracks]),
        np.array([t.lon_deg for t in tracks]),
        np.array([t.alt_amsl_m for t in tracks]),
    )
    centre = ned.mean(axis=0)
    lat, lon, alt = frame.to_geodetic(*centre)
    spread = float(np.max(np.linalg.norm(ned[:, :2] - centre[:2], axis=1)))
    courses = np.radians([t.course_deg for t in tracks])
    speeds = np.array([t.ground_speed_mps for t in tracks])
    velocities = np.stack([speeds * np.cos(courses), speeds * np.sin(courses)], axis=1)
    mean_velocity = velocities.mean(axis=0)
    velocity_spread = float(np.max(np.linalg.norm(velocities - mean_velocity, axis=1)))
    speed = float(np.hypot(*mean_velocity))
    heading = math.atan2(mean_velocity[1], mean_velocity[0]) % (2 * math.pi) if speed >= _MOVING_MPS else math.nan
    distance = math.nan
    if vehicle is not None and vehicle.position_valid:
        offset = LocalFrame(vehicle.lat_deg, vehicle.lon_deg, vehicle.alt_amsl_m).to_ned(lat, lon, alt)
        distance = float(np.linalg.norm(offset))
    return TrackedTarget(
        lat_deg=lat,
        lon_deg=lon,
        alt_amsl_m=alt,
        horizontal_accuracy_m=max(t.error_m for t in tracks) + spread,
        vel_north_mps=float(mean_velocity[0]),
        vel_east_mps=float(mean_velocity[1]),
        velocity_accuracy_mps=velocity_spread,
        heading_rad=heading,
        distance_m=distance,
        members=len(tracks),
    )


def tracking_geo_status(target: TrackedTarget | None) -> mavlink.MAVLink_camera_tracking_geo_status_message:
    """CAMERA_TRACKING_GEO_STATUS: ACTIVE with the target, IDLE with every field unknown when there is none."""
    if target is None:
        nan = math.nan
        return mavlink.MAVLink_camera_tracking_geo_status_message(
            mavlink.CAMERA_TRACKING_STATUS_FLAGS_IDLE, 0, 0, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, 0
        )
    return mavlink.MAVLink_camera_tracking_geo_status_message(
        mavlink.CAMERA_TRACKING_STATUS_FLAGS_ACTIVE,
        int(round(target.lat_deg * 1e7)),
        int(round(target.lon_deg * 1e7)),
        float(target.alt_amsl_m),
        float(target.horizontal_accuracy_m),
        math.nan,  # geotags assume flat ground: no vertical accuracy
        float(target.vel_north_mps),
        float(target.vel_east_mps),
        math.nan,
        float(target.velocity_accuracy_mps),
        float(target.distance_m),
        float(target.heading_rad),
        math.nan,
        0,
    )


def confirmed_counts(tracks: Iterable[GeoTrack]) -> dict[str, int]:
    """Confident tracks per species."""
    counts: dict[str, int] = {}
    for track in tracks:
        if track.confident:
            counts[track.species] = counts.get(track.species, 0) + 1
    return counts


def counts_statustexts(counts: Mapping[str, int], prefix: str = "WL") -> list[mavlink.MAVLink_statustext_message]:
    """The counts as STATUSTEXT lines of at most 50 characters, most numerous species first."""
    if any(n < 0 for n in counts.values()):
        raise ValueError(f"counts must be >= 0, got {dict(counts)}")
    parts = [f"{species} {n}" for species, n in sorted(counts.items(), key=lambda item: (-item[1], item[0])) if n > 0]
    if not parts:
        parts = ["no animals confirmed"]
    lines: list[str] = []
    line = prefix
    for part in parts:
        candidate = f"{line} {part}" if line == prefix else f"{line}, {part}"
        if len(candidate) > STATUSTEXT_MAX_CHARS and line != prefix:
            lines.append(line)
            candidate = f"{prefix} {part}"
        line = candidate[:STATUSTEXT_MAX_CHARS]
    lines.append(line)
    return [
        mavlink.MAVLink_statustext_message(mavlink.MAV_SEVERITY_INFO, text.encode("ascii", "replace"), 0, 0)
        for text in lines
    ]


class MessageSender(Protocol):
    def send(self, message: mavlink.MAVLink_message) -> bool: ...


class GcsPublisher:
    """Sends tracking status and counts when each is due; call :meth:`update` every control tick."""

    def __init__(self, sender: MessageSender, config: GcsConfig, clock: Callable[[], float] = time.monotonic) -> None:
        self.sender = sender
        self.config = config
        self._clock = clock
        self._next_tracking_s = -math.inf
        self._next_counts_s = -math.inf
        self._was_tracking = False
        self.sent: dict[str, int] = {"CAMERA_TRACKING_GEO_STATUS": 0, "STATUSTEXT": 0}

    def update(
        self, followed: Sequence[GeoTrack], counts: Mapping[str, int], vehicle: VehicleState | None = None
    ) -> None:
        if not self.config.enabled:
            return
        now = self._clock()
        target = followed_target(followed, vehicle)
        # one IDLE when following stops, so the GCS clears the marker, then silence
        if (target is not None or self._was_tracking) and now >= self._next_tracking_s:
            self._send(tracking_geo_status(target))
            self._next_tracking_s = now + self.config.tracking_interval_s
            self._was_tracking = target is not None
        if now >= self._next_counts_s:
            for message in counts_statustexts(counts, self.config.counts_prefix):
                self._send(message)
            self._next_counts_s = now + self.config.counts_interval_s

    def _send(self, message: mavlink.MAVLink_message) -> None:
        if self.sender.send(message):
            self.sent[message.get_type()] += 1


class ProxySender:
    """Signed sending through the app's SigningProxy, as (system_id, component_id)."""

    def __init__(self, proxy, system_id: int, component_id: int) -> None:
        self._proxy = proxy
        self._system_id = system_id
        self._component_id = component_id

    def send(self, message: mavlink.MAVLink_message) -> bool:
        return self._proxy.send(message, self._system_id, self._component_id)


class MavsdkDirectSender:
    """Unsigned sending through MAVSDK's MavlinkDirect plugin; construct and use it inside the running event loop."""

    def __init__(self, system) -> None:
        self._direct = MavlinkDirectAsync(system)
        self._pending: set[asyncio.Task] = set()
        self.failures = 0

    def send(self, message: mavlink.MAVLink_message) -> bool:
        task = asyncio.get_running_loop().create_task(self._direct.send_message(mavsdk_direct_message(message)))
        self._pending.add(task)
        task.add_done_callback(self._done)
        return True

    async def drain(self) -> None:
        """Wait for every message handed over so far to leave."""
        await asyncio.gather(*self._pending, return_exceptions=True)

    def _done(self, task: asyncio.Task) -> None:
        self._pending.discard(task)
        if not task.cancelled() and task.exception() is not None:
            self.failures += 1
            log.warning("GCS message not sent: %s", task.exception())


def mavsdk_direct_message(message: mavlink.MAVLink_message):
    """The MAVSDK MavlinkMessage with ``message``'s fields as JSON (NaN becomes null)."""
    fields = {}
    for name in message.get_fieldnames():
        value = getattr(message, name)
        if isinstance(value, bytes):
            value = value.decode("ascii", "replace").rstrip("\x00")
        elif isinstance(value, float) and not math.isfinite(value):
            value = None
        fields[name] = value
    return MavlinkMessage(message_name=message.get_type(), fields_json=json.dumps(fields))
