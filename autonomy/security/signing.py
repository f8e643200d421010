"""MAVLink 2 message signing on pymavlink encoders and parsers.

A signature is a 48-bit SHA-256 MAC over the packet and a timestamp counted in
10 microsecond steps since 2015-01-01 UTC. A receiver keeps the newest
timestamp of each (system, component, link) stream and drops replays, so a
sender's timestamp must start from the wall clock and only go up.
"""

from __future__ import annotations

import time

from pymavlink.dialects.v20 import common as mavlink

from autonomy.security.keys import KEY_BYTES

_SIGNING_EPOCH_S = 1420070400  # 2015-01-01T00:00:00Z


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


def require_signed(mav: mavlink.MAVLink, key: bytes, allow_unsigned: frozenset[int] = frozenset()) -> None:
    """Make the parser ``mav`` drop messages not signed with ``key``, except the message ids in ``allow_unsigned``."""
    _check_key(key)
    mav.signing.secret_key = key
    mav.signing.sign_outgoing = False
    mav.signing.timestamp = max(mav.signing.timestamp, signing_timestamp())
    # always a callback, even refusing everything, so pymavlink counts each rejection
    mav.signing.allow_unsigned_callback = lambda _mav, msg_id: msg_id in allow_unsigned


def rejected_count(mav: mavlink.MAVLink) -> int:
    """Messages the parser ``mav`` dropped for a missing or bad signature."""
    return mav.signing.reject_count


def _check_key(key: bytes) -> None:
    if not isinstance(key, bytes) or len(key) != KEY_BYTES:
        raise ValueError(f"a signing key is {KEY_BYTES} bytes")
