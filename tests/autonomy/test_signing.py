"""Signing keys on disk, and MAVSDK flying a signing simulator through the app's SigningProxy."""

from __future__ import annotations

import asyncio
import contextlib
import os
import socket
from collections.abc import Callable

import pytest
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.offboard import OffboardAsync, VelocityNedYaw
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from pymavlink.dialects.v20 import common as mavlink

from autonomy.security import (
    SecurityConfig,
    SigningKeyError,
    SigningProxy,
    key_from_passphrase,
    load_signing_key,
    mavlink_endpoint,
    sign_outgoing,
    signing_timestamp,
    write_signing_key,
)
from sim.vehicle import SimVehicle


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def test_key_round_trips_through_an_owner_only_file(tmp_path):
    key = os.urandom(32)
    path = write_signing_key(tmp_path / "mavlink.key", key)
    assert path.stat().st_mode & 0o777 == 0o600
    assert load_signing_key(path) == key


@pytest.mark.parametrize("mode", [0o640, 0o604, 0o660, 0o644])
def test_key_readable_by_group_or_others_is_refused(tmp_path, mode):
    path = write_signing_key(tmp_path / "mavlink.key", os.urandom(32))
    path.chmod(mode)
    with pytest.raises(SigningKeyError, match=r"mavlink.key: signing key permissions .* run chmod 600"):
        load_signing_key(path)


def test_raw_32_byte_key_file_is_accepted(tmp_path):
    path = tmp_path / "raw.key"
    key = os.urandom(32)
    path.write_bytes(key)
    path.chmod(0o600)
    assert load_signing_key(path) == key


@pytest.mark.parametrize("content", [b"abc", b"zz" * 32, b"00" * 31])
def test_malformed_key_is_refused_naming_the_file(tmp_path, content):
    path = tmp_path / "bad.key"
    path.write_bytes(content)
    path.chmod(0o600)
    with pytest.raises(SigningKeyError, match=r"bad.key: a signing key is 32 raw bytes or 64 hex characters, got"):
        load_signing_key(path)


def test_missing_key_file_is_a_clear_error(tmp_path):
    with pytest.raises(SigningKeyError, match=r"missing.key: cannot read signing key"):
        load_signing_key(tmp_path / "missing.key")


def test_an_empty_passphrase_or_a_short_key_is_refused_saying_why(tmp_path):
    with pytest.raises(SigningKeyError, match="passphrase must not be empty"):
        key_from_passphrase("")
    with pytest.raises(SigningKeyError, match="a signing key is 32 bytes, got 31"):
        write_signing_key(tmp_path / "short.key", os.urandom(31))
    assert not (tmp_path / "short.key").exists()


def test_passphrase_key_is_sha256_of_the_phrase():
    # the FIPS 180-2 test vector for SHA-256("abc")
    assert key_from_passphrase("abc").hex() == "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"


@pytest.mark.parametrize("link_id, accepted", [(0, True), (255, True), (256, False), (-1, False)])
def test_a_signing_link_id_is_one_byte(link_id, accepted):
    encoder = mavlink.MAVLink(None)
    if accepted:
        sign_outgoing(encoder, os.urandom(32), link_id)
        assert encoder.signing.link_id == link_id and encoder.signing.sign_outgoing
    else:
        with pytest.raises(ValueError, match=f"link_id must be 0..255, got {link_id}"):
            sign_outgoing(encoder, os.urandom(32), link_id)


def test_the_signing_clock_counts_10_us_units_from_2015():
    # 2015-01-01T00:00:00Z is 1420070400 s after the Unix epoch; one day later is 86400 * 100000 units.
    assert signing_timestamp(1420070400.0 + 86400.0) == 86400 * 100_000
    assert signing_timestamp(1000.0) == 0, "a clock before 2015 counts as its start"


@pytest.mark.parametrize("key", [b"k" * 31, b"k" * 33, "k" * 32])
def test_a_key_that_is_not_32_bytes_cannot_sign(key):
    with pytest.raises((ValueError, TypeError)):
        sign_outgoing(mavlink.MAVLink(None), key)


@pytest.mark.parametrize(
    "url", ["tcp://127.0.0.1:14550", "udp://127.0.0.1:14550", "udpin://127.0.0.1", "udpout://:14550"]
)
def test_the_relay_takes_only_a_udpin_or_udpout_url_with_host_and_port(url):
    with pytest.raises(ValueError, match="udpin://HOST:PORT or udpout://HOST:PORT"):
        SigningProxy(url, os.urandom(32))


def test_signing_without_key_file_is_a_config_error():
    with pytest.raises(ValueError, match="key_file"):
        SecurityConfig(signing=True)


async def _first(subscription, predicate, timeout_s: float):
    async def wait():
        async for value in subscription:
            if predicate(value):
                return value

    return await asyncio.wait_for(wait(), timeout_s)


async def _fly_through_proxy(
    tmp_path, beside: Callable[[int], contextlib.AbstractContextManager] = contextlib.nullcontext
) -> dict:
    """Arm and climb in offboard through the relay; ``beside(port)`` runs alongside on the relay's vehicle port."""
    key = os.urandom(32)
    key_file = write_signing_key(tmp_path / "mavlink.key", key)
    port = free_udp_port()
    vehicle = SimVehicle(target=f"udp://127.0.0.1:{port}", gimbal=False, speedup=2.0, signing_key=key).start()
    security = SecurityConfig(signing=True, key_file=str(key_file), link_id=7)
    try:
        with mavlink_endpoint(f"udpin://127.0.0.1:{port}", security) as (mavsdk_url, proxy), beside(port):
            mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.COMPANION_COMPUTER))
            try:
                await mavsdk.add_any_connection(mavsdk_url)
                system = await mavsdk.first_autopilot(timeout_s=5.0)
                assert system is not None, "MAVSDK heard no autopilot through the signing proxy"
                action, offboard, telemetry = ActionAsync(system), OffboardAsync(system), TelemetryAsync(system)
                await asyncio.wait_for(action.arm(), 5.0)
                await _first(telemetry.subscribe_armed(), bool, 5.0)
                climb = VelocityNedYaw(0.0, 0.0, -2.0, 0.0)
                await offboard.set_velocity_ned(climb)
                await asyncio.wait_for(offboard.start(), 5.0)
                position = await _first(telemetry.subscribe_position(), lambda p: p.relative_altitude_m > 3.0, 20.0)
                # the app's own GCS message goes out signed through the same proxy
                sent = proxy.send(mavlink.MAVLink_statustext_message(6, b"WL zebra:3", 0, 0), 1, 191)
                return {
                    "altitude": position.relative_altitude_m,
                    "rejected": vehicle.rejected_unsigned,
                    "proxy_rejected": proxy.rejected,
                    "statustext_sent": sent,
                    "truth": vehicle.truth(),
                }
            finally:
                mavsdk.destroy()
    finally:
        vehicle.stop()


def test_mavsdk_arms_and_flies_a_signing_vehicle_through_the_proxy(tmp_path):
    result = asyncio.run(asyncio.wait_for(_fly_through_proxy(tmp_path), 60.0))
    assert result["truth"].armed and result["truth"].mode == "OFFBOARD"
    assert result["altitude"] > 3.0
    assert result["rejected"] == 0, "the vehicle dropped messages the proxy should have signed"
    assert result["proxy_rejected"] == 0
    assert result["statustext_sent"]


async def _arm_without_proxy() -> tuple[bool, bool]:
    port = free_udp_port()
    vehicle = SimVehicle(
        target=f"udp://127.0.0.1:{port}", gimbal=False, speedup=2.0, signing_key=os.urandom(32)
    ).start()
    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.COMPANION_COMPUTER))
    try:
        await mavsdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        system = await mavsdk.first_autopilot(timeout_s=5.0)
        assert system is not None
        try:
            await asyncio.wait_for(ActionAsync(system).arm(), 6.0)
            accepted = True
        except Exception:  # MAVSDK's ActionError (no answer) or our timeout: either way, not armed by it
            accepted = False
        return accepted, vehicle.truth().armed
    finally:
        mavsdk.destroy()
        vehicle.stop()


def test_unsigned_mavsdk_cannot_arm_a_signing_vehicle():
    accepted, armed = asyncio.run(asyncio.wait_for(_arm_without_proxy(), 30.0))
    assert not accepted and not armed


async def _listen_to_unsigned_vehicle() -> tuple[bool, int, int]:
    port = free_udp_port()
    vehicle = SimVehicle(target=f"udp://127.0.0.1:{port}", gimbal=False, speedup=2.0).start()
    try:
        with SigningProxy(f"udpin://127.0.0.1:{port}", os.urandom(32)) as proxy:
            mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.COMPANION_COMPUTER))
            try:
                await mavsdk.add_any_connection(proxy.mavsdk_url)
                system = await mavsdk.first_autopilot(timeout_s=2.0)
            finally:
                mavsdk.destroy()
            return system is not None, proxy.rejected, proxy.passed_to_mavsdk
    finally:
        vehicle.stop()


def test_proxy_hides_a_vehicle_that_does_not_sign():
    heard, rejected, passed = asyncio.run(asyncio.wait_for(_listen_to_unsigned_vehicle(), 30.0))
    assert not heard, "MAVSDK must not see an autopilot whose messages are unsigned"
    assert rejected > 20 and passed == 0
