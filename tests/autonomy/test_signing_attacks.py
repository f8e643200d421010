"""Attacks on the signing relay from a third socket on the vehicle link: peer hijack, stream poisoning, replay.

Three loopback sockets stand around a :class:`SigningProxy`: the genuine
vehicle (signs with the key), MAVSDK (listens on the proxy's MAVSDK URL, as
MAVSDK's udpin does) and an attacker who can reach the proxy's vehicle port but
holds no key.
"""

from __future__ import annotations

import asyncio
import os
import select
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import pytest
from pymavlink.dialects.v20 import common as mavlink

from autonomy.security import SigningProxy, signing_timestamp
from sim.vehicle.protocol import AUTOPILOT_COMPONENT_ID, SYSTEM_ID
from tests.autonomy.test_signing import _fly_through_proxy

LOOPBACK = "127.0.0.1"
WAIT_S = 2.0
NEWEST_TIMESTAMP = 2**48 - 2  # the largest timestamp the 48-bit field carries, less one


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind((LOOPBACK, 0))
        return probe.getsockname()[1]


class Endpoint:
    """One loopback UDP socket with a pymavlink encoder (signing when given a key) and a non-verifying parser."""

    def __init__(
        self, system_id: int, component_id: int, key: bytes | None = None, port: int = 0, timestamp: int | None = None
    ) -> None:
        self.socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.socket.bind((LOOPBACK, port))
        self.encoder = mavlink.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
        if key is not None:
            self.encoder.signing.secret_key = key
            self.encoder.signing.sign_outgoing = True
            self.encoder.signing.timestamp = signing_timestamp() if timestamp is None else timestamp
        self.parser = mavlink.MAVLink(None)
        self.parser.robust_parsing = True

    @property
    def address(self) -> tuple[str, int]:
        return self.socket.getsockname()

    def send(self, message: mavlink.MAVLink_message, to: tuple[str, int]) -> bytes:
        data = message.pack(self.encoder)
        self.socket.sendto(data, to)
        return data

    def send_raw(self, data: bytes, to: tuple[str, int]) -> None:
        self.socket.sendto(data, to)

    def receive(self, timeout_s: float) -> list[tuple[mavlink.MAVLink_message, tuple[str, int]]]:
        """Whatever arrives within ``timeout_s`` of the first datagram (empty if nothing came)."""
        ready, _, _ = select.select([self.socket], [], [], timeout_s)
        if not ready:
            return []
        data, sender = self.socket.recvfrom(65535)
        return [(m, sender) for m in self.parser.parse_buffer(data) or [] if m.get_type() != "BAD_DATA"]

    def expect(self, kind: str) -> tuple[mavlink.MAVLink_message, tuple[str, int]]:
        """The next message of type ``kind``, skipping others; fails the test after WAIT_S."""
        end = time.monotonic() + WAIT_S
        while (left := end - time.monotonic()) > 0:
            for message, sender in self.receive(left):
                if message.get_type() == kind:
                    return message, sender
        pytest.fail(f"no {kind} arrived within {WAIT_S} s")

    def close(self) -> None:
        self.socket.close()


def heartbeat() -> mavlink.MAVLink_heartbeat_message:
    return mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4, 0, 0, 0, 3)


def attitude(mark: int) -> mavlink.MAVLink_attitude_message:
    return mavlink.MAVLink_attitude_message(mark, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def radio_status() -> mavlink.MAVLink_radio_status_message:
    return mavlink.MAVLink_radio_status_message(200, 190, 100, 40, 38, 0, 0)


def setpoint(mark: int) -> mavlink.MAVLink_set_position_target_local_ned_message:
    return mavlink.MAVLink_set_position_target_local_ned_message(
        mark, 1, 1, mavlink.MAV_FRAME_LOCAL_NED, 0b0000_1111_1100_0111, 0, 0, 0, 0.0, 0.0, -1.0, 0, 0, 0, 0, 0
    )


def forged(message: mavlink.MAVLink_message, system_id: int, component_id: int, link_id: int) -> bytes:
    """``message`` on the stream (system_id, component_id, link_id) signed with a wrong key and the newest timestamp."""
    encoder = mavlink.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
    encoder.signing.secret_key = os.urandom(32)
    encoder.signing.sign_outgoing = True
    encoder.signing.link_id = link_id
    encoder.signing.timestamp = NEWEST_TIMESTAMP
    return message.pack(encoder)


def signed(message: mavlink.MAVLink_message) -> bool:
    return bool(message.get_header().incompat_flags & mavlink.MAVLINK_IFLAG_SIGNED)


@dataclass
class Link:
    proxy: SigningProxy
    vehicle: Endpoint
    mavsdk: Endpoint
    attacker: Endpoint
    proxy_address: tuple[str, int]  # where the vehicle (and the attacker) send to
    relay: tuple[str, int]  # where MAVSDK hears the relay from, and so answers to
    key: bytes


@pytest.fixture
def link():
    """The relay between vehicle and MAVSDK, MAVSDK already hearing the vehicle, and an attacker beside them."""
    key = os.urandom(32)
    port = free_udp_port()
    proxy = SigningProxy(f"udpin://{LOOPBACK}:{port}", key).start()
    mavsdk_port = int(proxy.mavsdk_url.rsplit(":", 1)[1])
    vehicle = Endpoint(1, 1, key=key)
    mavsdk = Endpoint(245, 190, port=mavsdk_port)
    attacker = Endpoint(51, 68)  # a SiK radio's ids, as an injected RADIO_STATUS would carry
    proxy_address = (LOOPBACK, port)
    try:
        vehicle.send(heartbeat(), proxy_address)
        _, relay = mavsdk.expect("HEARTBEAT")
        # MAVSDK can hear that heartbeat before the relay counts it; a test reading the count must not race it.
        assert settled(lambda: proxy.passed_to_mavsdk, 1) == 1
        yield Link(proxy, vehicle, mavsdk, attacker, proxy_address, relay, key)
    finally:
        for endpoint in (vehicle, mavsdk, attacker):
            endpoint.close()
        proxy.stop()


def settled(count: Callable[[], int], expected: int) -> int:
    """``count()`` once it reaches ``expected`` or WAIT_S has passed: the relay counts a packet just after
    sending it, so the far end may hear the packet before the count moves."""
    end = time.monotonic() + WAIT_S
    while count() < expected and time.monotonic() < end:
        time.sleep(0.005)
    return count()


def _send_setpoint(link: Link, mark: int) -> tuple[list[int], list[int]]:
    """MAVSDK sends setpoint ``mark``: the marks of the signed setpoints that reached (the vehicle, the attacker)."""
    link.mavsdk.send(setpoint(mark), link.relay)
    ready, _, _ = select.select([link.vehicle.socket, link.attacker.socket], [], [], WAIT_S)
    assert ready, f"setpoint {mark} reached neither the vehicle nor the attacker"

    def setpoints(endpoint: Endpoint) -> list[int]:
        if endpoint.socket not in ready:
            return []
        return [
            m.time_boot_ms
            for m, _ in endpoint.receive(0.0)
            if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED" and signed(m)
        ]

    return setpoints(link.vehicle), setpoints(link.attacker)


def test_unsigned_radio_status_from_another_socket_never_diverts_setpoints(link):
    vehicle, mavsdk, attacker, proxy_address = link.vehicle, link.mavsdk, link.attacker, link.proxy_address
    rounds, delivered, diverted = 60, [], []
    for mark in range(rounds):
        vehicle.send(heartbeat(), proxy_address)
        mavsdk.expect("HEARTBEAT")
        attacker.send(radio_status(), proxy_address)
        mavsdk.expect("RADIO_STATUS")  # the relay has read the attacker's packet and, being allowed, passed it on
        delivered_now, diverted_now = _send_setpoint(link, mark)
        delivered += delivered_now
        diverted += diverted_now
    print(f"setpoints diverted to the attacker: {len(diverted)}/{rounds}, delivered to the vehicle: {len(delivered)}")
    assert diverted == []
    assert delivered == list(range(rounds))
    assert attacker.receive(0.2) == [], "the attacker heard the relay"


def _read_by_relay(link: Link, rejected_before: int, passed: str | None) -> None:
    """Wait until the relay has read the attacker's last datagram: MAVSDK heard it (``passed``) or it was rejected."""
    if passed is not None:
        link.mavsdk.expect(passed)
        return
    end = time.monotonic() + WAIT_S
    while link.proxy.rejected == rejected_before:
        assert time.monotonic() < end, "the relay never read the attacker's datagram"
        time.sleep(0.005)


def test_only_a_verified_packet_moves_where_commands_go(link):
    vehicle, mavsdk, attacker, proxy_address = link.vehicle, link.mavsdk, link.attacker, link.proxy_address
    captured = vehicle.send(attitude(0), proxy_address)
    assert _passed_before_marker(vehicle, mavsdk, proxy_address, 1) == [0, 1]
    unverified = {  # what the attacker sends, and what MAVSDK hears of it
        "forged signature": (forged(heartbeat(), 1, 1, vehicle.encoder.signing.link_id), None),
        "unsigned heartbeat": (heartbeat().pack(attacker.encoder), None),
        "unsigned radio status": (radio_status().pack(attacker.encoder), "RADIO_STATUS"),
        "replayed genuine packet": (captured, None),
    }
    for mark, (kind, (data, passed)) in enumerate(unverified.items(), start=2):
        rejected = link.proxy.rejected
        attacker.send_raw(data, proxy_address)
        _read_by_relay(link, rejected, passed)
        assert _send_setpoint(link, mark) == ([mark], []), f"the {kind} moved where commands go"
    # The vehicle itself moves to another port (a restarted link): its first signed packet takes the commands along.
    moved = Endpoint(1, 1, key=link.key)
    try:
        moved.send(heartbeat(), proxy_address)
        mavsdk.expect("HEARTBEAT")
        link.mavsdk.send(setpoint(99), link.relay)
        message, _ = moved.expect("SET_POSITION_TARGET_LOCAL_NED")
        assert message.time_boot_ms == 99 and signed(message)
        assert vehicle.receive(0.2) == [], "commands still went to the old address"
    finally:
        moved.close()


def test_a_frame_cut_short_by_another_socket_does_not_swallow_the_genuine_packets_after_it(link):
    # The first five bytes of a MAVLink 2 frame announcing a 28-byte payload: a datagram with no end to it.
    link.attacker.send_raw(bytes([mavlink.PROTOCOL_MARKER_V2, 28, 0, 0, 0]), link.proxy_address)
    assert _genuine_attitudes(link, 20) == list(range(20))
    assert _send_setpoint(link, 0) == ([0], [])


def test_genuine_telemetry_keeps_flowing_after_a_forged_packet_with_the_newest_timestamp(link):
    link.attacker.send_raw(forged(heartbeat(), 1, 1, link.vehicle.encoder.signing.link_id), link.proxy_address)
    accepted = _genuine_attitudes(link, 20)
    print(f"genuine packets accepted after the forged one: {len(accepted)}/20")
    assert accepted == list(range(20))
    assert link.proxy.rejected == 1


def _passed_before_marker(vehicle: Endpoint, mavsdk: Endpoint, proxy_address, marker: int) -> list[int]:
    """ATTITUDE marks MAVSDK hears up to a fresh genuine ``marker`` (the relay reads its vehicle socket in order)."""
    vehicle.send(attitude(marker), proxy_address)
    marks = []
    while marker not in marks:
        batch = mavsdk.receive(WAIT_S)
        assert batch, f"the genuine marker {marker} never reached MAVSDK"
        marks.extend(m.time_boot_ms for m, _ in batch if m.get_type() == "ATTITUDE")
    return marks


def test_replayed_genuine_packet_is_rejected(link):
    vehicle, mavsdk, attacker, proxy_address = link.vehicle, link.mavsdk, link.attacker, link.proxy_address
    captured = vehicle.send(attitude(1), proxy_address)
    assert _passed_before_marker(vehicle, mavsdk, proxy_address, 2) == [1, 2]
    attacker.send_raw(captured, proxy_address)
    assert _passed_before_marker(vehicle, mavsdk, proxy_address, 3) == [3]
    assert link.proxy.rejected == 1
    assert _send_setpoint(link, 4) == ([4], []), "a replayed signed packet moved where commands go"


def test_old_timestamp_replay_after_a_forged_packet_is_rejected(link):
    vehicle, mavsdk, attacker, proxy_address = link.vehicle, link.mavsdk, link.attacker, link.proxy_address
    captured = vehicle.send(attitude(1), proxy_address)
    assert _passed_before_marker(vehicle, mavsdk, proxy_address, 2) == [1, 2]
    attacker.send_raw(forged(attitude(99), 1, 1, vehicle.encoder.signing.link_id), proxy_address)
    attacker.send_raw(captured, proxy_address)
    assert _passed_before_marker(vehicle, mavsdk, proxy_address, 3) == [3]
    assert link.proxy.rejected == 2


class Flood:
    """An attacker without the key beside a real link: every 20 ms an unsigned RADIO_STATUS and a HEARTBEAT forged
    on the autopilot's stream with the newest timestamp, to ``port``; counts every datagram that comes back."""

    PERIOD_S = 0.02

    def __init__(self, port: int) -> None:
        self.endpoint = Endpoint(51, 68)
        self.target = (LOOPBACK, port)
        self.sent = 0
        self.heard = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self) -> "Flood":
        self._thread.start()
        return self

    def __exit__(self, *_exc: object) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.endpoint.close()

    def _run(self) -> None:
        while not self._stop.is_set():
            self.endpoint.send(radio_status(), self.target)
            self.endpoint.send_raw(forged(heartbeat(), SYSTEM_ID, AUTOPILOT_COMPONENT_ID, 0), self.target)
            self.sent += 1
            ready, _, _ = select.select([self.endpoint.socket], [], [], self.PERIOD_S)
            if ready:
                self.endpoint.socket.recv(65535)
                self.heard += 1


def test_mavsdk_flies_a_signing_vehicle_through_the_relay_while_an_attacker_floods_it(tmp_path):
    floods: list[Flood] = []

    def flood(port: int) -> Flood:
        floods.append(Flood(port))
        return floods[-1]

    result = asyncio.run(asyncio.wait_for(_fly_through_proxy(tmp_path, beside=flood), 60.0))
    attacker = floods[0]
    print(
        f"flood: {attacker.sent} rounds, {attacker.heard} datagrams reached the attacker, "
        f"relay rejected {result['proxy_rejected']}"
    )
    assert result["truth"].armed and result["truth"].mode == "OFFBOARD"
    assert result["altitude"] > 3.0
    assert attacker.sent > 10
    assert attacker.heard == 0, "the relay sent the attacker signed commands"
    assert result["proxy_rejected"] > 0


def _genuine_attitudes(link, count: int) -> list[int]:
    """The vehicle sends ``count`` signed ATTITUDE packets; the marks of those that reach MAVSDK, in order."""
    for mark in range(count):
        link.vehicle.send(attitude(mark), link.proxy_address)
    accepted: list[int] = []
    while len(accepted) < count and (batch := link.mavsdk.receive(WAIT_S)):
        accepted.extend(m.time_boot_ms for m, _ in batch if m.get_type() == "ATTITUDE")
    return accepted


def test_what_mavsdk_sends_reaches_the_vehicle_as_one_signed_stream_under_mavsdk_s_ids():
    # A relay on link id 7. The vehicle checks each packet as PX4 does: pymavlink's own verifier, whose
    # timestamps must rise within a stream (system, component, link).
    key = os.urandom(32)
    port = free_udp_port()
    proxy = SigningProxy(f"udpin://{LOOPBACK}:{port}", key, link_id=7).start()
    vehicle = Endpoint(1, 1, key=key)
    mavsdk = Endpoint(245, 190, port=int(proxy.mavsdk_url.rsplit(":", 1)[1]))
    verifier = mavlink.MAVLink(None)
    verifier.signing.secret_key = key
    verifier.robust_parsing = True
    try:
        vehicle.send(heartbeat(), (LOOPBACK, port))
        _, relay = mavsdk.expect("HEARTBEAT")
        # One datagram of bytes no dialect parses, then a genuine frame: the frame must still go through.
        arrived = []

        def read(wait_s: float) -> None:
            while select.select([vehicle.socket], [], [], wait_s)[0]:
                data = vehicle.socket.recv(65535)
                arrived.extend(m for m in verifier.parse_buffer(data) or [] if m.get_type() != "BAD_DATA")
                wait_s = 0.0

        # 300 in lock step, each sent once the one before has arrived (a burst could overflow a socket buffer
        # on a busy machine): the sequence number wraps from 255 to 0.
        for mark in range(300):
            if mark == 0:
                mavsdk.send_raw(b"\x00\x01junk" + setpoint(0).pack(mavsdk.encoder), relay)
            else:
                mavsdk.send(setpoint(mark), relay)
            end = time.monotonic() + WAIT_S
            while len(arrived) <= mark and time.monotonic() < end:
                read(0.05)
        assert [m.time_boot_ms for m in arrived] == list(range(300))
        assert all(m._signed and m.get_link_id() == 7 for m in arrived), "each packet signed on link 7"
        assert {(m.get_srcSystem(), m.get_srcComponent()) for m in arrived} == {(245, 190)}
        sequence = [m.get_seq() for m in arrived]
        assert all(b == (a + 1) % 256 for a, b in zip(sequence, sequence[1:])), sequence
        assert settled(lambda: proxy.signed_to_vehicle, 300) == 300
    finally:
        for endpoint in (vehicle, mavsdk):
            endpoint.close()
        proxy.stop()


def test_a_forged_frame_ahead_of_a_genuine_one_in_a_datagram_drops_only_itself(link):
    vehicle, mavsdk, proxy_address = link.vehicle, link.mavsdk, link.proxy_address
    passed = link.proxy.passed_to_mavsdk
    data = forged(attitude(98), 1, 1, vehicle.encoder.signing.link_id) + attitude(1).pack(vehicle.encoder)
    vehicle.send_raw(data, proxy_address)
    message, _ = mavsdk.expect("ATTITUDE")
    assert message.time_boot_ms == 1 and link.proxy.rejected == 1
    assert settled(lambda: link.proxy.passed_to_mavsdk, passed + 1) == passed + 1
    # The relay signs on link 0 unless told otherwise.
    link.mavsdk.send(setpoint(5), link.relay)
    arrived, _ = vehicle.expect("SET_POSITION_TARGET_LOCAL_NED")
    # A signed frame ends with link id, 6 timestamp bytes and a 6-byte signature.
    assert arrived.time_boot_ms == 5 and signed(arrived) and arrived.get_msgbuf()[-13] == 0


def test_the_newest_genuine_packet_replayed_at_once_is_rejected(link):
    vehicle, mavsdk, attacker, proxy_address = link.vehicle, link.mavsdk, link.attacker, link.proxy_address
    captured = vehicle.send(attitude(1), proxy_address)
    message, _ = mavsdk.expect("ATTITUDE")
    assert message.time_boot_ms == 1
    # Its timestamp equals the newest the relay has seen on that stream: not newer, so a replay.
    attacker.send_raw(captured, proxy_address)
    assert _passed_before_marker(vehicle, mavsdk, proxy_address, 2) == [2]
    assert link.proxy.rejected == 1


@pytest.mark.parametrize("other", ["component", "link"])
def test_each_signed_stream_keeps_its_own_timestamps(link, other):
    # The vehicle's camera (component 100), or the autopilot on a second radio (link 1), signs with a clock
    # a second behind the autopilot's first link: a stream of its own, new within the minute allowed, so each
    # of its packets is accepted though older than the other stream's newest.
    vehicle, mavsdk, proxy_address = link.vehicle, link.mavsdk, link.proxy_address
    behind = vehicle.encoder.signing.timestamp - 100_000
    second = Endpoint(1, 100 if other == "component" else 1, key=link.key, timestamp=behind)
    if other == "link":
        second.encoder.signing.link_id = 1
    try:
        heard = []
        for mark in range(1, 7):
            (vehicle if mark % 2 else second).send(attitude(mark), proxy_address)
            message, _ = mavsdk.expect("ATTITUDE")
            heard.append(message.time_boot_ms)
        assert heard == [1, 2, 3, 4, 5, 6] and link.proxy.rejected == 0
    finally:
        second.close()


def test_the_relay_sends_nothing_before_the_vehicle_is_heard_and_stops_promptly():
    proxy = SigningProxy(f"udpin://{LOOPBACK}:{free_udp_port()}", os.urandom(32)).start()
    try:
        assert proxy.send(heartbeat(), 245, 190) is False and proxy.signed_to_vehicle == 0
    finally:
        started = time.monotonic()
        proxy.stop()
        # Its thread polls every 0.1 s: it sees the stop well before stop() would give up on it (2 s).
        assert time.monotonic() - started < 1.0
