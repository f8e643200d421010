"""Cursor on Target (CoT) events for TAK: one event per confident animal, and a live UDP publisher.

``hae`` is the height above the WGS84 ellipsoid, ``H_msl + N`` with the
configured geoid separation N (``outputs.geoid_separation_m``); ``ce`` is the
geotag's horizontal error estimate.
"""

from __future__ import annotations

import math
import socket
import time
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from datetime import datetime, timedelta, timezone

from autonomy.export.config import CotConfig
from autonomy.export.sightings import RunRecord
from autonomy.types import GeoTrack

HOW_MACHINE_DERIVED = "m-p"


def cot_time(moment: datetime) -> str:
    """CoT's XML dateTime in UTC with a Z suffix and milliseconds."""
    return moment.astimezone(timezone.utc).strftime("%Y-%m-%dT%H:%M:%S.%f")[:-3] + "Z"


def animal_uid(config: CotConfig, run_id: str, track_id: int) -> str:
    """Stable per animal: the same run and track always give the same uid, so TAK updates one marker."""
    return f"{config.uid_prefix}-{run_id}-{track_id}"


def cot_event(
    track: GeoTrack,
    uid: str,
    observed_at: datetime,
    config: CotConfig,
    geoid_separation_m: float,
    now: datetime | None = None,
) -> str:
    """One ``<event>`` document: generated ``now``, valid from ``observed_at``, stale ``stale_s`` after now."""
    now = now or datetime.now(timezone.utc)
    event = ET.Element(
        "event",
        version="2.0",
        uid=uid,
        type=config.type,
        how=HOW_MACHINE_DERIVED,
        time=cot_time(now),
        start=cot_time(observed_at),
        stale=cot_time(now + timedelta(seconds=config.stale_s)),
    )
    ET.SubElement(
        event,
        "point",
        lat=f"{track.lat_deg:.8f}",
        lon=f"{track.lon_deg:.8f}",
        hae=f"{track.alt_amsl_m + geoid_separation_m:.3f}",
        ce=f"{track.error_m:.3f}",
        le=f"{config.le_m:.1f}",
    )
    detail = ET.SubElement(event, "detail")
    ET.SubElement(detail, "contact", callsign=f"{track.species} {track.track_id}")
    if math.isfinite(track.ground_speed_mps) and math.isfinite(track.course_deg):
        ET.SubElement(detail, "track", course=f"{track.course_deg:.1f}", speed=f"{track.ground_speed_mps:.2f}")
    ET.SubElement(detail, "remarks").text = f"WildLive {track.species}, track {track.track_id}"
    return ET.tostring(event, encoding="unicode")


def run_cot_events(
    run: RunRecord, config: CotConfig, geoid_separation_m: float, now: datetime | None = None
) -> list[str]:
    now = now or datetime.now(timezone.utc)
    return [
        cot_event(
            a.track, animal_uid(config, run.run_id, a.track.track_id), a.recorded_at, config, geoid_separation_m, now
        )
        for a in run.animals
    ]


class CotPublisher:
    """Sends CoT events over UDP, one event per datagram, at most one per animal every ``live_interval_s``.

    The socket is connected, never bound to a listening address: it only sends.
    """

    def __init__(self, config: CotConfig, geoid_separation_m: float, run_id: str, clock=time.monotonic) -> None:
        self._config = config
        self._geoid_separation_m = geoid_separation_m
        self._run_id = run_id
        self._clock = clock
        self._last_sent: dict[int, float] = {}
        address = socket.getaddrinfo(config.udp_host, config.udp_port, type=socket.SOCK_DGRAM)[0]
        self._socket = socket.socket(address[0], socket.SOCK_DGRAM)
        self._socket.connect(address[4])

    def publish(self, geotracks: Iterable[GeoTrack], observed_at: datetime) -> int:
        """Send the confident tracks that are due; returns how many events went out."""
        now_mono = self._clock()
        now = datetime.now(timezone.utc)
        sent = 0
        for track in geotracks:
            if not track.confident:
                continue
            last = self._last_sent.get(track.track_id)
            if last is not None and now_mono - last < self._config.live_interval_s:
                continue
            uid = animal_uid(self._config, self._run_id, track.track_id)
            payload = cot_event(track, uid, observed_at, self._config, self._geoid_separation_m, now)
            try:
                self._socket.send(payload.encode("utf-8"))
            except OSError:
                # No route or nobody listening (ICMP refused): live CoT is best effort, the run folder keeps the data.
                continue
            self._last_sent[track.track_id] = now_mono
            sent += 1
        return sent

    def close(self) -> None:
        self._socket.close()
