"""A signing relay between the vehicle link and MAVSDK, which has no MAVLink signing of its own.

MAVSDK 4.x exposes no signing API (neither its Python wrapper nor libcmavsdk
has one), so the app puts this relay on the configured vehicle endpoint and
gives MAVSDK a loopback URL instead. Every packet from the vehicle must carry a
valid signature before it is passed on; every message MAVSDK sends (commands,
setpoints, gimbal, heartbeats) is re-signed before it leaves. The app's own
messages (GCS tracking status, STATUSTEXT) go out signed through :meth:`send`.

Vehicle URLs: ``udpin://HOST:PORT`` (listen there and answer whoever sent the
last packet whose signature verified) or ``udpout://HOST:PORT`` (send to that
address). Unlike MAVSDK's udpin, an unsigned packet, even one of the message
ids let through unsigned, never moves where commands go: anyone who can reach
the port could otherwise redirect every signed setpoint to themselves. MAVSDK
connects to :attr:`SigningProxy.mavsdk_url`, a UDP port on 127.0.0.1 only.
"""

from __future__ import annotations

import logging
import select
import socket
import threading
from urllib.parse import urlparse

from pymavlink.dialects.v20 import common as mavlink

from autonomy.security.signing import catch_up, rejected_count, sign_outgoing, signed_parser

log = logging.getLogger(__name__)

_POLL_S = 0.1
# SiK radios inject RADIO_STATUS themselves and cannot sign it; ArduPilot accepts it unsigned for the same reason
DEFAULT_ALLOW_UNSIGNED = frozenset({mavlink.MAVLINK_MSG_ID_RADIO_STATUS})


class SigningProxy:
    def __init__(
        self,
        vehicle_url: str,
        key: bytes,
        link_id: int = 0,
        allow_unsigned: frozenset[int] = DEFAULT_ALLOW_UNSIGNED,
    ) -> None:
        self.vehicle_url = vehicle_url
        self._key = key
        self._link_id = link_id
        self._vehicle, self._vehicle_peer = _vehicle_socket(vehicle_url)
        self._listen_to_peer = self._vehicle_peer is None
        self._from_vehicle = signed_parser(key, allow_unsigned)
        self._from_mavsdk = mavlink.MAVLink(None)
        self._from_mavsdk.robust_parsing = True
        self._encoders: dict[tuple[int, int], mavlink.MAVLink] = {}
        self._send_lock = threading.Lock()
        mavsdk_port = _free_loopback_port()
        self._mavsdk = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._mavsdk.bind(("127.0.0.1", 0))
        self._mavsdk.connect(("127.0.0.1", mavsdk_port))
        # select() also wakes for a queued ICMP error, after which a blocking recv could wait forever
        self._mavsdk.setblocking(False)
        self._vehicle.setblocking(False)
        self.mavsdk_url = f"udpin://127.0.0.1:{mavsdk_port}"
        self.passed_to_mavsdk = 0
        self.signed_to_vehicle = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    @property
    def rejected(self) -> int:
        """Packets from the vehicle side dropped for a missing or wrong signature."""
        return rejected_count(self._from_vehicle)

    def start(self) -> "SigningProxy":
        if self._thread is not None:
            raise RuntimeError("signing proxy already started")
        self._thread = threading.Thread(target=self._run, name="mavlink-signing-proxy", daemon=True)
        self._thread.start()
        log.info(
            "MAVLink signing on %s (link id %d); MAVSDK connects to %s",
            self.vehicle_url,
            self._link_id,
            self.mavsdk_url,
        )
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        self._vehicle.close()
        self._mavsdk.close()

    def __enter__(self) -> "SigningProxy":
        return self.start()

    def __exit__(self, *_exc: object) -> None:
        self.stop()

    def send(self, message: mavlink.MAVLink_message, system_id: int, component_id: int) -> bool:
        """Sign ``message`` as coming from (system_id, component_id) and send it to the vehicle."""
        with self._send_lock:
            encoder = self._encoder(system_id, component_id)
            catch_up(encoder)
            data = message.pack(encoder)
            # pack() stamps the sequence number but only MAVLink.send() moves it on: without this every
            # packet would carry 0, and the autopilot would count the link as losing nearly every packet.
            encoder.seq = (encoder.seq + 1) % 256
            return self._to_vehicle(data)

    def _encoder(self, system_id: int, component_id: int) -> mavlink.MAVLink:
        encoder = self._encoders.get((system_id, component_id))
        if encoder is None:
            encoder = mavlink.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
            sign_outgoing(encoder, self._key, self._link_id)
            self._encoders[(system_id, component_id)] = encoder
        return encoder

    def _to_vehicle(self, data: bytes) -> bool:
        if self._vehicle_peer is None:
            return False  # no verified packet heard yet, so nowhere to send
        try:
            self._vehicle.sendto(data, self._vehicle_peer)
        except OSError as exc:
            log.debug("send to vehicle %s failed: %s", self._vehicle_peer, exc)
            return False
        self.signed_to_vehicle += 1
        return True

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                ready, _, _ = select.select([self._vehicle, self._mavsdk], [], [], _POLL_S)
            except (OSError, ValueError):
                return  # sockets closed by stop()
            if self._vehicle in ready:
                self._relay_from_vehicle()
            if self._mavsdk in ready:
                self._relay_from_mavsdk()

    def _relay_from_vehicle(self) -> None:
        try:
            data, sender = self._vehicle.recvfrom(65535)
        except OSError:
            return
        before = self.rejected
        for message in self._from_vehicle.parse_datagram(data):
            if message.get_type() == "BAD_DATA":
                continue
            if self._listen_to_peer and message.get_signed():
                self._vehicle_peer = sender
            try:
                self._mavsdk.send(message.get_msgbuf())
                self.passed_to_mavsdk += 1
            except OSError:
                pass  # MAVSDK not listening yet
        if self.rejected > before and (before == 0 or self.rejected % 100 == 0):
            log.warning("dropped %d unsigned or badly signed MAVLink packets from %s so far", self.rejected, sender)

    def _relay_from_mavsdk(self) -> None:
        try:
            data = self._mavsdk.recv(65535)
        except OSError:
            return
        for message in self._from_mavsdk.parse_buffer(data) or []:
            if message.get_type() == "BAD_DATA":
                log.debug("MAVSDK sent a message this dialect cannot re-sign: %s", message)
                continue
            self.send(message, message.get_srcSystem(), message.get_srcComponent())


def _vehicle_socket(url: str) -> tuple[socket.socket, tuple[str, int] | None]:
    parsed = urlparse(url)
    if parsed.scheme not in ("udpin", "udpout") or parsed.hostname is None or parsed.port is None:
        raise ValueError(f"MAVLink signing needs a udpin://HOST:PORT or udpout://HOST:PORT vehicle URL, got {url!r}")
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    if parsed.scheme == "udpin":
        sock.bind((parsed.hostname, parsed.port))
        return sock, None
    sock.connect((parsed.hostname, parsed.port))
    return sock, (parsed.hostname, parsed.port)


def _free_loopback_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]
