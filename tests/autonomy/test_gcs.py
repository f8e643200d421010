"""GCS messages: the followed target's CAMERA_TRACKING_GEO_STATUS and the counts STATUSTEXT, built and delivered."""

from __future__ import annotations

import asyncio
import math
import os
import socket
import time

import numpy as np
import pytest
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from pymavlink.dialects.v20 import common as mavlink

from autonomy.gcs import (
    GcsConfig,
    GcsPublisher,
    MavsdkDirectSender,
    ProxySender,
    confirmed_counts,
    counts_statustexts,
    followed_target,
    tracking_geo_status,
)
from autonomy.geo import LocalFrame
from autonomy.security import SigningProxy
from autonomy.types import GeoTrack, VehicleState

HOME = LocalFrame(0.02, 36.90, 1780.0)


def track(
    track_id: int,
    north: float,
    east: float,
    species: str = "zebra",
    confident: bool = True,
    error_m: float = 3.0,
    speed: float = 0.0,
    course: float = 0.0,
) -> GeoTrack:
    lat, lon, alt = HOME.to_geodetic(north, east, 0.0)
    return GeoTrack(track_id, species, confident, lat, lon, alt, error_m, speed, course, 0.0, 1.0)


def roundtrip(message):
    """Pack with one pymavlink codec and parse with another, as a GCS would receive it."""
    encoder = mavlink.MAVLink(None, srcSystem=1, srcComponent=191)
    parser = mavlink.MAVLink(None)
    return parser.parse_buffer(message.pack(encoder))[0]


def test_single_animal_is_reported_where_it_is_with_its_velocity():
    target = followed_target([track(1, 120.0, -40.0, error_m=4.5, speed=2.0, course=90.0)])
    lat, lon, _ = HOME.to_geodetic(120.0, -40.0, 0.0)
    assert target.lat_deg == pytest.approx(lat, abs=1e-9) and target.lon_deg == pytest.approx(lon, abs=1e-9)
    assert target.horizontal_accuracy_m == pytest.approx(4.5)
    assert target.vel_north_mps == pytest.approx(0.0, abs=1e-9) and target.vel_east_mps == pytest.approx(2.0)
    assert target.heading_rad == pytest.approx(math.pi / 2)
    assert target.members == 1


def test_herd_centroid_and_accuracy_cover_every_member():
    offsets = [(100.0, 0.0), (110.0, 30.0), (90.0, -30.0), (140.0, 0.0)]
    herd = [track(i, n, e, error_m=2.0 + i) for i, (n, e) in enumerate(offsets)]
    target = followed_target(herd)
    north, east = np.mean(offsets, axis=0)  # 110, 0
    centre_lat, centre_lon, _ = HOME.to_geodetic(north, east, 0.0)
    assert target.lat_deg == pytest.approx(centre_lat, abs=1e-7)
    assert target.lon_deg == pytest.approx(centre_lon, abs=1e-7)
    farthest = max(math.hypot(n - north, e - east) for n, e in offsets)  # (90, -30): sqrt(400 + 900)
    assert target.horizontal_accuracy_m == pytest.approx(5.0 + farthest, abs=0.05)
    assert math.isnan(target.heading_rad), "a herd standing still has no heading"


def test_distance_from_the_vehicle_is_filled_when_its_position_is_known():
    lat, lon, alt = HOME.to_geodetic(0.0, 0.0, -80.0)
    vehicle = VehicleState(0.0, lat, lon, alt, 80.0, (0.0, 0.0, 0.0), 0.0, 0.0, 0.0)
    target = followed_target([track(1, 60.0, 0.0)], vehicle)
    assert target.distance_m == pytest.approx(100.0, abs=0.1)  # 60 m away, 80 m below


def test_tracking_status_round_trips_through_mavlink():
    target = followed_target([track(1, 50.0, 50.0, error_m=6.0, speed=1.5, course=180.0)])
    parsed = roundtrip(tracking_geo_status(target))
    assert parsed.get_type() == "CAMERA_TRACKING_GEO_STATUS"
    assert parsed.tracking_status == mavlink.CAMERA_TRACKING_STATUS_FLAGS_ACTIVE
    assert parsed.lat == round(target.lat_deg * 1e7) and parsed.lon == round(target.lon_deg * 1e7)
    assert parsed.alt == pytest.approx(target.alt_amsl_m, abs=1e-3)
    assert parsed.h_acc == pytest.approx(6.0)
    assert parsed.vel_n == pytest.approx(-1.5, abs=1e-6) and parsed.vel_e == pytest.approx(0.0, abs=1e-6)
    assert parsed.hdg == pytest.approx(math.pi, abs=1e-6)
    idle = roundtrip(tracking_geo_status(None))
    assert idle.tracking_status == mavlink.CAMERA_TRACKING_STATUS_FLAGS_IDLE and math.isnan(idle.h_acc)


def test_counts_name_every_species_within_the_statustext_limit():
    counts = {
        "zebra": 12,
        "giraffe": 2,
        "elephant": 7,
        "grevys zebra": 3,
        "reticulated giraffe": 1,
        "african buffalo": 40,
        "thomsons gazelle": 9,
    }
    texts = [roundtrip(m).text for m in counts_statustexts(counts)]
    assert all(len(t) <= 50 and t.startswith("WL ") for t in texts)
    joined = ", ".join(t[3:] for t in texts)
    for species, n in counts.items():
        assert f"{species} {n}" in joined
    assert joined.index("african buffalo 40") < joined.index("zebra 12") < joined.index("thomsons gazelle 9")
    assert len(texts) >= 2


def test_confirmed_counts_count_only_confident_tracks():
    tracks = [track(1, 0, 0), track(2, 1, 1), track(3, 2, 2, species="giraffe"), track(4, 3, 3, confident=False)]
    assert confirmed_counts(tracks) == {"zebra": 2, "giraffe": 1}
    assert [roundtrip(m).text for m in counts_statustexts({})] == ["WL no animals confirmed"]


class Recorder:
    def __init__(self) -> None:
        self.messages = []

    def send(self, message) -> bool:
        self.messages.append(message)
        return True


def test_publisher_keeps_its_intervals_and_clears_the_target_once():
    now = [0.0]
    recorder = Recorder()
    publisher = GcsPublisher(recorder, GcsConfig(tracking_interval_s=1.0, counts_interval_s=5.0), clock=lambda: now[0])
    herd = [track(1, 100, 0), track(2, 105, 5)]
    for tick in range(100):  # 6 s at 10 Hz following, then 4 s with nothing followed
        now[0] = tick * 0.1
        publisher.update(herd if now[0] < 6.0 else [], {"zebra": 2})
    kinds = [(m.get_type(), getattr(m, "tracking_status", None)) for m in recorder.messages]
    active = kinds.count(("CAMERA_TRACKING_GEO_STATUS", mavlink.CAMERA_TRACKING_STATUS_FLAGS_ACTIVE))
    idle = kinds.count(("CAMERA_TRACKING_GEO_STATUS", mavlink.CAMERA_TRACKING_STATUS_FLAGS_IDLE))
    assert active == 6 and idle == 1
    assert publisher.sent["STATUSTEXT"] == 2  # at 0 s and 5 s
    assert publisher.sent["CAMERA_TRACKING_GEO_STATUS"] == 7


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def receive(sock: socket.socket, parser, seconds: float) -> list:
    sock.settimeout(0.1)
    messages, end = [], time.monotonic() + seconds
    while time.monotonic() < end:
        try:
            data = sock.recv(65535)
        except socket.timeout:
            continue
        messages.extend(m for m in parser.parse_buffer(data) or [] if m.get_type() != "BAD_DATA")
    return messages


def test_proxy_sender_delivers_signed_messages():
    key = os.urandom(32)
    vehicle = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    vehicle.bind(("127.0.0.1", 0))
    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True
    parser.signing.secret_key = key
    parser.signing.allow_unsigned_callback = lambda _mav, _msg_id: False
    try:
        with SigningProxy(f"udpout://127.0.0.1:{vehicle.getsockname()[1]}", key) as proxy:
            publisher = GcsPublisher(ProxySender(proxy, 1, 191), GcsConfig())
            publisher.update([track(1, 10, 10)], {"zebra": 1})
            heard = receive(vehicle, parser, 0.5)
    finally:
        vehicle.close()
    assert sorted(m.get_type() for m in heard) == ["CAMERA_TRACKING_GEO_STATUS", "STATUSTEXT"]
    assert parser.signing.goodsig_count == 2 and all(m.get_srcComponent() == 191 for m in heard)


async def _through_mavsdk() -> list:
    port = free_udp_port()
    autopilot = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    autopilot.bind(("127.0.0.1", 0))
    autopilot.setblocking(False)
    encoder = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True
    heartbeat = mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4, 0, 0, 3, 3)
    heard = []

    async def be_an_autopilot():
        while True:
            autopilot.sendto(heartbeat.pack(encoder), ("127.0.0.1", port))
            try:
                while True:
                    heard.extend(
                        m for m in parser.parse_buffer(autopilot.recv(65535)) or [] if m.get_type() != "BAD_DATA"
                    )
            except BlockingIOError:
                pass
            await asyncio.sleep(0.05)

    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.COMPANION_COMPUTER))
    beating = asyncio.create_task(be_an_autopilot())
    try:
        await mavsdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        system = await mavsdk.first_autopilot(timeout_s=5.0)
        sender = MavsdkDirectSender(system)
        GcsPublisher(sender, GcsConfig()).update([track(1, 30, -20, speed=1.0, course=45.0)], {"giraffe": 4})
        await sender.drain()
        await asyncio.sleep(0.3)
        assert sender.failures == 0
    finally:
        beating.cancel()
        mavsdk.destroy()
        autopilot.close()
    return [m for m in heard if m.get_type() in ("CAMERA_TRACKING_GEO_STATUS", "STATUSTEXT")]


def test_mavsdk_direct_sender_reaches_the_autopilot():
    heard = asyncio.run(asyncio.wait_for(_through_mavsdk(), 30.0))
    by_type = {m.get_type(): m for m in heard}
    assert by_type["STATUSTEXT"].text == "WL giraffe 4"
    status = by_type["CAMERA_TRACKING_GEO_STATUS"]
    lat, lon, _ = HOME.to_geodetic(30.0, -20.0, 0.0)
    assert status.lat == round(lat * 1e7) and status.lon == round(lon * 1e7)
    assert status.vel_n == pytest.approx(math.cos(math.radians(45.0)), abs=1e-5)
    assert math.isnan(status.v_acc)
