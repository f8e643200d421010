"""The signing relay's own life (start, log, thread, stop, udpout) and the verifier's stream rules at their edges."""

from __future__ import annotations

import logging
import os
import socket
import threading
import time

import pytest
from pymavlink.dialects.v20 import common as mavlink

from autonomy.security import SigningProxy
from autonomy.security.keys import SigningKeyError, key_from_passphrase
from autonomy.security.signing import sign_outgoing, signed_parser
from tests.autonomy.test_signing_attacks import LOOPBACK, Endpoint, free_udp_port, heartbeat, settled
from tests.autonomy.test_signing_attacks import link  # noqa: F401 (the fixture)

THREAD = "mavlink-signing-proxy"
NEW_STREAM_LAG = 60 * 100_000  # a minute of 10 us signing ticks


def _relay_threads() -> list[threading.Thread]:
    return [t for t in threading.enumerate() if t.name == THREAD and t.is_alive()]


def test_the_relay_says_where_it_signs_runs_in_a_daemon_thread_and_stops_it(caplog):
    url = f"udpin://{LOOPBACK}:{free_udp_port()}"
    proxy = SigningProxy(url, os.urandom(32), link_id=3)
    assert proxy.vehicle_url == url
    with caplog.at_level(logging.INFO, logger="autonomy.security.proxy"):
        proxy.start()
    try:
        assert f"MAVLink signing on {url} (link id 3); MAVSDK connects to {proxy.mavsdk_url}" in caplog.messages
        # A daemon thread: a relay left running never keeps the app's process alive after it exits.
        (thread,) = _relay_threads()
        assert thread.daemon
        with pytest.raises(RuntimeError) as started:
            proxy.start()
        assert str(started.value) == "signing proxy already started"
    finally:
        proxy.stop()
    assert _relay_threads() == []


def test_a_udpout_relay_sends_to_its_vehicle_and_says_when_a_send_fails():
    key = os.urandom(32)
    vehicle = Endpoint(1, 1, key=key)
    # Not started: no relay thread reads the socket, so the kernel's "port unreachable" reaches the next send.
    proxy = SigningProxy(f"udpout://{LOOPBACK}:{vehicle.address[1]}", key)
    try:
        # udpout knows its vehicle from the start: the app's own messages go out before anything is heard.
        assert proxy.send(heartbeat(), 1, 191)
        message, _ = vehicle.expect("HEARTBEAT")
        assert message.get_header().incompat_flags & mavlink.MAVLINK_IFLAG_SIGNED
        vehicle.close()
        # Nobody there now: the refusal comes back after a send, and the next send reports it.
        sent = []
        while len(sent) < 40 and False not in sent:
            sent.append(proxy.send(heartbeat(), 1, 191))
            time.sleep(0.05)
        assert sent[-1] is False
        assert proxy.signed_to_vehicle == 1 + sent.count(True)
    finally:
        proxy.stop()


def test_rejections_are_logged_on_the_first_and_then_every_hundredth(link, caplog):
    unsigned = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    with caplog.at_level(logging.WARNING, logger="autonomy.security.proxy"):
        # Genuine traffic is not worth a warning, however much of it there is.
        for _ in range(3):
            link.vehicle.send(heartbeat(), link.proxy_address)
            link.mavsdk.expect("HEARTBEAT")
        for _ in range(100):
            link.attacker.send_raw(heartbeat().pack(unsigned), link.proxy_address)
            time.sleep(0.001)
        assert settled(lambda: link.proxy.rejected, 100) == 100
        # The relay logs just after counting: wait for the second line, then a little for any line too many.
        settled(lambda: sum(r.levelno == logging.WARNING for r in caplog.records), 2)
        time.sleep(0.1)
    warnings = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    sender = str(link.attacker.address)
    assert warnings == [
        f"dropped 1 unsigned or badly signed MAVLink packets from {sender} so far",
        f"dropped 100 unsigned or badly signed MAVLink packets from {sender} so far",
    ]


def _accepted(parser, packet: bytes) -> int:
    return sum(m.get_type() != "BAD_DATA" for m in parser.parse_datagram(packet))


def _signed(key: bytes, component: int, link_id: int, timestamp: int) -> bytes:
    encoder = mavlink.MAVLink(None, srcSystem=1, srcComponent=component)
    sign_outgoing(encoder, key, link_id)
    encoder.signing.timestamp = timestamp
    return heartbeat().pack(encoder)


def test_an_encoder_signs_on_link_zero_unless_told():
    encoder = mavlink.MAVLink(None)
    sign_outgoing(encoder, os.urandom(32))
    packet = heartbeat().pack(encoder)
    assert packet[-13] == 0  # the signature block: link id, 6 timestamp bytes, 6 signature bytes


def test_two_links_of_one_component_are_two_streams_even_at_the_same_timestamp():
    key = os.urandom(32)
    parser = signed_parser(key)
    now = parser.signing.timestamp
    for link_id in (0, 1):
        assert _accepted(parser, _signed(key, 1, link_id, now)) == 1, link_id
    assert _accepted(parser, _signed(key, 1, 1, now)) == 0  # the same packet again is a replay


def test_a_stream_first_heard_may_start_a_minute_behind_the_clock_to_the_tick():
    key = os.urandom(32)
    parser = signed_parser(key)
    oldest = parser.signing.timestamp - NEW_STREAM_LAG
    assert _accepted(parser, _signed(key, 1, 0, oldest)) == 1
    assert _accepted(parser, _signed(key, 2, 0, oldest - 1)) == 0


def test_key_errors_say_exactly_what_is_wrong():
    with pytest.raises(SigningKeyError) as empty:
        key_from_passphrase("")
    assert str(empty.value) == "signing passphrase must not be empty"
    with pytest.raises(ValueError) as short:
        sign_outgoing(mavlink.MAVLink(None), b"k" * 31)
    assert str(short.value) == "a signing key is 32 bytes"


def test_mavsdk_talks_to_the_relay_on_unprivileged_loopback_ports(link):
    # The app runs as an ordinary service user, who cannot bind a port below 1024.
    host, port = link.relay
    assert host == LOOPBACK and port >= 1024
    assert int(link.proxy.mavsdk_url.rsplit(":", 1)[1]) >= 1024


def test_a_relay_in_use_reports_its_port_as_taken():
    port = free_udp_port()
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as holder:
        holder.bind((LOOPBACK, port))
        with pytest.raises(OSError):
            SigningProxy(f"udpin://{LOOPBACK}:{port}", os.urandom(32))
