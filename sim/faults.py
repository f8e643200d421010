"""Fault injection for the closed loop: a MAVLink relay that can cut or corrupt the link, and a faulty camera.

* :class:`MavlinkRelay` sits between the simulated vehicle and the app as a
  radio would: the vehicle sends to the relay, the relay forwards to the app's
  port and carries the app's replies back. :meth:`MavlinkRelay.cut` drops
  everything both ways (a radio out of range); :meth:`MavlinkRelay.set_filter`
  rewrites or drops vehicle messages on the way (NaN attitude, a lost global
  position estimate).
* :class:`FaultyCamera` wraps a frame source: it can freeze (``read`` blocks,
  as a stuck driver does) or disappear (``read`` reports the end of frames).
"""

from __future__ import annotations

import math
import select
import socket
import threading
import time
from collections.abc import Callable

from pymavlink.dialects.v20 import common as mavlink

MessageFilter = Callable[[mavlink.MAVLink_message], "mavlink.MAVLink_message | None"]

_POLL_S = 0.05
_ATTITUDE_FIELDS = {
    "ATTITUDE": ("roll", "pitch", "yaw", "rollspeed", "pitchspeed", "yawspeed"),
    "ATTITUDE_QUATERNION": ("q1", "q2", "q3", "q4", "rollspeed", "pitchspeed", "yawspeed"),
}
_POSITION_MESSAGES = frozenset({"GLOBAL_POSITION_INT", "LOCAL_POSITION_NED"})


def nan_attitude(message: mavlink.MAVLink_message) -> mavlink.MAVLink_message:
    """The message with every attitude float set to NaN (a corrupted estimator output)."""
    for name in _ATTITUDE_FIELDS.get(message.get_type(), ()):
        setattr(message, name, math.nan)
    return message


def without_position(message: mavlink.MAVLink_message) -> mavlink.MAVLink_message | None:
    """None for position estimates: an autopilot that lost GPS stops publishing its global position."""
    return None if message.get_type() in _POSITION_MESSAGES else message


class MavlinkRelay:
    """Forwards UDP MAVLink between the vehicle (which sends to ``listen_port``) and the app on ``app_port``."""

    def __init__(self, listen_port: int, app_port: int, host: str = "127.0.0.1") -> None:
        self._vehicle_side = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._vehicle_side.bind((host, listen_port))
        self._app_side = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._app_side.bind((host, 0))
        self._app_address = (host, app_port)
        self._vehicle_address: tuple[str, int] | None = None
        self._parser = mavlink.MAVLink(None)
        self._parser.robust_parsing = True
        self._encoders: dict[tuple[int, int], mavlink.MAVLink] = {}
        self._cut = False
        self._filter: MessageFilter | None = None
        self.dropped = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def cut(self, lost: bool) -> None:
        """Drop every datagram in both directions while ``lost``."""
        self._cut = lost

    def set_filter(self, message_filter: MessageFilter | None) -> None:
        """Pass vehicle messages through ``message_filter`` (None: forward them untouched)."""
        self._filter = message_filter

    def start(self) -> "MavlinkRelay":
        self._thread = threading.Thread(target=self._run, name="mavlink-relay", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self._vehicle_side.close()
        self._app_side.close()

    def _run(self) -> None:
        sockets = [self._vehicle_side, self._app_side]
        while not self._stop.is_set():
            readable, _, _ = select.select(sockets, [], [], _POLL_S)
            for sock in readable:
                try:
                    data, address = sock.recvfrom(65535)
                except OSError:
                    continue
                if sock is self._vehicle_side:
                    self._vehicle_address = address
                    self._forward(self._app_side, self._downlink(data), self._app_address)
                elif self._vehicle_address is not None:
                    self._forward(self._vehicle_side, data, self._vehicle_address)

    def _forward(self, sock: socket.socket, data: bytes | None, address: tuple[str, int]) -> None:
        if self._cut or data is None:
            self.dropped += 1
            return
        try:
            sock.sendto(data, address)
        except OSError:
            pass  # the far side is not listening (yet, or any more): a radio would lose it too

    def _downlink(self, data: bytes) -> bytes | None:
        message_filter = self._filter
        if message_filter is None:
            return data
        out = b""
        for message in self._parser.parse_buffer(data) or []:
            if message.get_type() == "BAD_DATA":
                continue
            kept = message_filter(message)
            if kept is not None:
                out += self._pack(kept)
        return out or None

    def _pack(self, message: mavlink.MAVLink_message) -> bytes:
        key = (message.get_srcSystem(), message.get_srcComponent())
        encoder = self._encoders.get(key)
        if encoder is None:
            encoder = mavlink.MAVLink(None, srcSystem=key[0], srcComponent=key[1])
            self._encoders[key] = encoder
        encoder.seq = message.get_seq()
        return message.pack(encoder, force_mavlink1=False)


class FaultyCamera:
    """A frame source that can freeze (no frames while frozen) or disappear (no frames ever again)."""

    def __init__(self, source) -> None:
        self.source = source
        self._frozen = threading.Event()
        self._gone = False
        self._closed = False

    def freeze(self, frozen: bool) -> None:
        if frozen:
            self._frozen.set()
        else:
            self._frozen.clear()

    def disappear(self) -> None:
        self._gone = True

    def read(self):
        while self._frozen.is_set() and not self._closed and not self._gone:
            time.sleep(_POLL_S)
        if self._gone or self._closed:
            return None
        return self.source.read()

    def close(self) -> None:
        self._closed = True
        self.source.close()
