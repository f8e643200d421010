"""MAVLink 2 message signing on pymavlink encoders and parsers.

A signature is the first 48 bits of SHA-256(key + header + payload + CRC +
link id + timestamp), the timestamp counted in 10 microsecond steps since
2015-01-01 UTC. A receiver keeps the newest timestamp of each (system,
component, link) stream and drops replays, so a sender's timestamp must start
from the wall clock and only go up.
"""

from __future__ import annotations

import hashlib
import hmac
import time

from pymavlink.dialects.v20 import common as mavlink

from autonomy.security.keys import KEY_BYTES

_SIGNING_EPOCH_S = 1420070400  # 2015-01-01T00:00:00Z
_SIGNATURE_BYTES = 6
_TIMESTAMP_BYTES = 6
_NEW_STREAM_LAG = 60 * 100_000  # a stream first heard may start up to a minute behind our clock (MAVLink spec)


def signing_timestamp(now_s: float | None = None) -> int:
    """The signing clock: 10 µs units since 2015-01-01 UTC."""
    now = time.time() if now_s is None else now_s
    return int(max(now - _SIGNING_EPOCH_S, 0.0) * 100_000)


def sign_outgoing(mav: mavlink.MAVLink, key: bytes, link_id: int = 0) -> None:
    """Make every message packed with ``mav`` carry a signature made with ``key``."""
    _check_key(key)
    if not 0 <= link_id <= 255:
        raise ValueError(f"link_id must be 0..255, got {link_id}")
    mav.signing.secret_key = key
    mav.signing.sign_outgoing = True
    mav.signing.link_id = link_id
    mav.signing.timestamp = max(mav.signing.timestamp, signing_timestamp())


def catch_up(mav: mavlink.MAVLink) -> None:
    """Move a signing encoder's timestamp up to the wall clock (it otherwise advances one step a message)."""
    mav.signing.timestamp = max(mav.signing.timestamp, signing_timestamp())


class VerifyingParser(mavlink.MAVLink):
    """A pymavlink parser whose signature check proves the signature before it touches any stream's timestamp.

    pymavlink 2.4.50 stores a stream's timestamp before comparing signatures, so
    one forged packet stamped near 2^48 made every later genuine packet of that
    stream look like a replay. Here nothing changes unless the signature is good.
    """

    def parse_datagram(self, data: bytes) -> list[mavlink.MAVLink_message]:
        """The messages in one UDP datagram.

        A datagram carries whole frames, so a frame left unfinished by an earlier datagram is dropped, not
        completed with this one's bytes: otherwise five bytes from anyone who can reach the port would
        swallow the genuine packets after them until the parser found its way back to a frame start.
        """
        self.buf = bytearray()
        self.buf_index = 0
        self.expected_length = mavlink.HEADER_LEN_V1 + 2
        return self.parse_buffer(data) or []

    def check_signature(self, msgbuf: bytearray, srcSystem: int, srcComponent: int) -> bool:
        signing = self.signing
        if signing.secret_key is None or not signature_valid(signing.secret_key, bytes(msgbuf)):
            return False
        signature_block = msgbuf[-(1 + _TIMESTAMP_BYTES + _SIGNATURE_BYTES) :]
        link_id = signature_block[0]
        timestamp = int.from_bytes(signature_block[1 : 1 + _TIMESTAMP_BYTES], "little")
        stream = (link_id, srcSystem, srcComponent)
        newest = signing.stream_timestamps.get(stream)
        fresh = timestamp > newest if newest is not None else timestamp + _NEW_STREAM_LAG >= signing.timestamp
        if not fresh:
            return False
        signing.stream_timestamps[stream] = timestamp
        signing.timestamp = max(signing.timestamp, timestamp)
        return True


def signature_valid(key: bytes, packet: bytes) -> bool:
    """Whether the signed MAVLink 2 ``packet`` (signature block included) was signed with ``key``."""
    expected = hashlib.sha256(key + packet[:-_SIGNATURE_BYTES]).digest()[:_SIGNATURE_BYTES]
    return hmac.compare_digest(expected, packet[-_SIGNATURE_BYTES:])  # constant time: timing leaks no signature bytes


def signed_parser(key: bytes, allow_unsigned: frozenset[int] = frozenset()) -> VerifyingParser:
    """A parser that drops messages not signed with ``key`` or replayed, except the message ids in ``allow_unsigned``.

    A message it passes reports ``get_signed()`` true only when its signature
    was verified; one let through by ``allow_unsigned`` reports false.
    """
    _check_key(key)
    parser = VerifyingParser(None)
    parser.robust_parsing = True
    parser.signing.secret_key = key
    parser.signing.timestamp = signing_timestamp()
    # always a callback, even refusing everything, so pymavlink counts each rejection
    parser.signing.allow_unsigned_callback = lambda _mav, msg_id: msg_id in allow_unsigned
    return parser


def rejected_count(mav: mavlink.MAVLink) -> int:
    """Messages the parser ``mav`` dropped for a missing or bad signature."""
    return mav.signing.reject_count


def _check_key(key: bytes) -> None:
    if not isinstance(key, bytes) or len(key) != KEY_BYTES:
        raise ValueError(f"a signing key is {KEY_BYTES} bytes")
