"""MAVLink 2 over UDP, the way PX4 SITL talks to an offboard API: send to a target, hear replies on the same socket."""

from __future__ import annotations

import hashlib
import hmac
import logging
import socket
import time
from dataclasses import dataclass
from urllib.parse import urlparse

from pymavlink.dialects.v20 import common as mavlink

log = logging.getLogger(__name__)

_SIGNING_EPOCH_S = 1420070400  # MAVLink signing timestamps count 10 µs steps from 2015-01-01 UTC
_SIGNATURE_BYTES = 6


@dataclass(frozen=True)
class UdpTarget:
    host: str
    port: int

    @classmethod
    def parse(cls, url: str) -> "UdpTarget":
        """'udp://HOST:PORT' (also 'udpout://'): where the client listens, e.g. MAVSDK's udpin."""
        parsed = urlparse(url)
        if parsed.scheme not in ("udp", "udpout") or not parsed.hostname or not parsed.port:
            raise ValueError(f"target must look like udp://HOST:PORT, got {url!r}")
        return cls(parsed.hostname, parsed.port)


def _signing_now() -> int:
    return int(max(time.time() - _SIGNING_EPOCH_S, 0.0) * 100_000)


class _SignatureFirstParser(mavlink.MAVLink):
    """pymavlink's parser, proving a packet's signature before its replay check may store the stream's timestamp.

    pymavlink 2.4.50 stores the timestamp first, so one forged packet stamped
    near 2^48 would lock every genuine packet of that stream out; an autopilot
    does not behave so.
    """

    def check_signature(self, msgbuf: bytearray, srcSystem: int, srcComponent: int) -> bool:
        packet = bytes(msgbuf)
        digest = hashlib.sha256(self.signing.secret_key + packet[:-_SIGNATURE_BYTES]).digest()[:_SIGNATURE_BYTES]
        return hmac.compare_digest(digest, packet[-_SIGNATURE_BYTES:]) and super().check_signature(
            msgbuf, srcSystem, srcComponent
        )


class MavlinkLink:
    """One UDP socket and the MAVLink framing for one component id.

    With a ``signing_key`` (32 bytes) every message sent is signed, and every
    message received without a valid signature is dropped and counted in
    ``rejected``, as an autopilot with MAVLink 2 signing enabled does.
    """

    def __init__(self, target: UdpTarget, system_id: int = 1, signing_key: bytes | None = None) -> None:
        if signing_key is not None and len(signing_key) != 32:
            raise ValueError(f"a MAVLink signing key is 32 bytes, got {len(signing_key)}")
        self.target = target
        self._socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._socket.bind(("0.0.0.0", 0))
        self._socket.setblocking(False)
        self._system_id = system_id
        self._encoders: dict[int, mavlink.MAVLink] = {}
        self._signing_key = signing_key
        self._parser = mavlink.MAVLink(None) if signing_key is None else _SignatureFirstParser(None)
        self._parser.robust_parsing = True
        if signing_key is not None:
            self._parser.signing.secret_key = signing_key
            self._parser.signing.timestamp = _signing_now()
            # a callback refusing everything, so pymavlink counts each rejection
            self._parser.signing.allow_unsigned_callback = lambda _mav, _msg_id: False
        self.uplink_blocked = False

    @property
    def rejected(self) -> int:
        """Messages dropped for a missing or wrong signature."""
        return self._parser.signing.reject_count

    @property
    def local_port(self) -> int:
        return self._socket.getsockname()[1]

    def send(self, message: mavlink.MAVLink_message, component_id: int = 1) -> None:
        encoder = self._encoders.get(component_id)
        if encoder is None:
            encoder = mavlink.MAVLink(None, srcSystem=self._system_id, srcComponent=component_id)
            if self._signing_key is not None:
                encoder.signing.secret_key = self._signing_key
                encoder.signing.sign_outgoing = True
            self._encoders[component_id] = encoder
        if self._signing_key is not None:
            encoder.signing.timestamp = max(encoder.signing.timestamp, _signing_now())
        data = message.pack(encoder)
        encoder.seq = (encoder.seq + 1) % 256  # as MAVLink.send() would: a real autopilot numbers its packets
        try:
            self._socket.sendto(data, (self.target.host, self.target.port))
        except OSError as exc:
            # nobody listening yet (ICMP port unreachable) is normal before the client starts
            log.debug("send to %s:%d failed: %s", self.target.host, self.target.port, exc)

    def receive(self) -> list[mavlink.MAVLink_message]:
        """Every message that arrived since the last call (none while the uplink is blocked)."""
        messages: list[mavlink.MAVLink_message] = []
        while True:
            try:
                data = self._socket.recv(65535)
            except (BlockingIOError, InterruptedError):
                break
            except OSError as exc:
                log.debug("receive failed: %s", exc)
                break
            if self.uplink_blocked:
                continue
            for message in self._parser.parse_buffer(data) or []:
                if message.get_type() != "BAD_DATA":
                    messages.append(message)
        return messages

    def close(self) -> None:
        self._socket.close()
