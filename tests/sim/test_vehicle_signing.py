"""MAVLink 2 signing in the simulator, exercised with a raw pymavlink client on the vehicle's target port."""

from __future__ import annotations

import os
import socket
import time

import pytest
from pymavlink.dialects.v20 import common as mavlink

from sim.vehicle import SimVehicle

KEY = os.urandom(32)
SIGNING_EPOCH_S = 1420070400


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


class RawClient:
    """A ground station as bare as it gets: one UDP socket and a pymavlink codec, optionally signing."""

    def __init__(self, port: int, key: bytes | None, verify_key: bytes | None = None) -> None:
        self.socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.socket.bind(("127.0.0.1", port))
        self.socket.settimeout(0.1)
        self.encoder = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
        if key is not None:
            self.encoder.signing.secret_key = key
            self.encoder.signing.sign_outgoing = True
            self.encoder.signing.link_id = 3
            self.encoder.signing.timestamp = int((time.time() - SIGNING_EPOCH_S) * 100_000)
        self.parser = mavlink.MAVLink(None)
        self.parser.robust_parsing = True
        if verify_key is not None:
            self.parser.signing.secret_key = verify_key
            self.parser.signing.timestamp = int((time.time() - SIGNING_EPOCH_S) * 100_000)
        self.vehicle: tuple[str, int] | None = None

    def receive(self, seconds: float) -> list:
        messages = []
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            try:
                data, sender = self.socket.recvfrom(65535)
            except socket.timeout:
                continue
            self.vehicle = sender
            messages.extend(m for m in self.parser.parse_buffer(data) or [] if m.get_type() != "BAD_DATA")
        return messages

    def send(self, message) -> None:
        assert self.vehicle is not None, "no vehicle heard yet"
        self.socket.sendto(message.pack(self.encoder), self.vehicle)

    def arm_and_wait_ack(self, seconds: float = 1.5) -> list:
        self.send(
            mavlink.MAVLink_command_long_message(1, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
        )
        return [
            m
            for m in self.receive(seconds)
            if m.get_type() == "COMMAND_ACK" and m.command == mavlink.MAV_CMD_COMPONENT_ARM_DISARM
        ]

    def close(self) -> None:
        self.socket.close()


@pytest.fixture
def signed_vehicle():
    port = free_udp_port()
    vehicle = SimVehicle(target=f"udp://127.0.0.1:{port}", gimbal=False, speedup=2.0, signing_key=KEY)
    vehicle.start()
    yield vehicle, port
    vehicle.stop()


def test_unsigned_arm_is_ignored_and_signed_arm_is_accepted(signed_vehicle):
    vehicle, port = signed_vehicle
    unsigned = RawClient(port, key=None)
    try:
        assert any(m.get_type() == "HEARTBEAT" for m in unsigned.receive(1.5))
        assert unsigned.arm_and_wait_ack() == []
        assert not vehicle.truth().armed
        assert vehicle.rejected_unsigned >= 1
    finally:
        unsigned.close()
    signed = RawClient(port, key=KEY)
    try:
        signed.receive(1.2)
        acks = signed.arm_and_wait_ack()
        assert [a.result for a in acks] == [mavlink.MAV_RESULT_ACCEPTED]
        assert vehicle.truth().armed
    finally:
        signed.close()


def test_command_signed_with_another_key_is_rejected(signed_vehicle):
    vehicle, port = signed_vehicle
    impostor = RawClient(port, key=bytes(32))
    try:
        impostor.receive(1.2)
        before = vehicle.rejected_unsigned
        assert impostor.arm_and_wait_ack() == []
        assert not vehicle.truth().armed
        assert vehicle.rejected_unsigned > before
    finally:
        impostor.close()


def test_forged_packet_with_the_newest_timestamp_does_not_lock_out_the_key_holder(signed_vehicle):
    vehicle, port = signed_vehicle
    signed = RawClient(port, key=KEY)
    try:
        signed.receive(1.2)
        # the signed client's own stream (its ids and link id), a wrong key, the largest timestamp but one
        forger = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
        forger.signing.secret_key = os.urandom(32)
        forger.signing.sign_outgoing = True
        forger.signing.link_id = signed.encoder.signing.link_id
        forger.signing.timestamp = 2**48 - 2
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as attacker:
            attacker.sendto(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(forger), signed.vehicle)
        acks = signed.arm_and_wait_ack()
        assert [a.result for a in acks] == [mavlink.MAV_RESULT_ACCEPTED], "the genuine signed arm was refused"
        assert vehicle.rejected_unsigned == 1, "the vehicle should have dropped the forged packet and nothing else"
        assert vehicle.truth().armed
    finally:
        signed.close()


def test_signed_vehicle_sends_only_messages_signed_with_its_key(signed_vehicle):
    _vehicle, port = signed_vehicle
    right = RawClient(port, key=None, verify_key=KEY)
    try:
        heard = right.receive(1.5)
        assert {"HEARTBEAT", "GLOBAL_POSITION_INT"} <= {m.get_type() for m in heard}
        assert right.parser.signing.goodsig_count == len(heard)
    finally:
        right.close()
    wrong = RawClient(port, key=None, verify_key=bytes(32))
    try:
        assert wrong.receive(1.0) == []
        assert wrong.parser.signing.badsig_count > 0
    finally:
        wrong.close()


def test_no_gps_fix_reports_no_fix_and_no_utc():
    port = free_udp_port()
    client = RawClient(port, key=None)
    vehicle = SimVehicle(target=f"udp://127.0.0.1:{port}", gimbal=False, speedup=2.0, gps_fix=False).start()
    try:
        heard = client.receive(1.5)
        gps = [m for m in heard if m.get_type() == "GPS_RAW_INT"]
        times = [m for m in heard if m.get_type() == "SYSTEM_TIME"]
        assert gps and all(m.fix_type == mavlink.GPS_FIX_TYPE_NO_FIX and m.satellites_visible == 0 for m in gps)
        assert times and all(m.time_unix_usec == 0 for m in times)
        vehicle.set_gps_fix(True)
        heard = client.receive(1.0)
        assert any(m.get_type() == "GPS_RAW_INT" and m.fix_type == mavlink.GPS_FIX_TYPE_3D_FIX for m in heard)
        utc = [m.time_unix_usec / 1e6 for m in heard if m.get_type() == "SYSTEM_TIME"]
        assert utc and abs(utc[-1] - time.time()) < 5.0
    finally:
        vehicle.stop()
        client.close()
