"""``--vehicle dry``: a recorded flight as the app's vehicle. Telemetry comes from the recording; commands go nowhere.

The link accepts every command and sends none (commands.jsonl records them, as
for any run). The vehicle it stands for obeys mode requests, so the flight
mode and armed state the app reads are the ones it asked for (the recording's
own until it asks): a recorded pilot's mode change must not read as the
pilot taking over a replay. Position, attitude and gimbal come from the
recording at the app clock plus ``offset_s``.
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import AsyncIterator, Callable
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import common as mavlink

from autonomy.app.vehicle import VehicleSession, ground_below
from autonomy.geo import LocalFrame
from autonomy.telemetry.spec import TimedTelemetry
from autonomy.types import Setpoint, VehicleState
from autonomy.vehicle_link import CommandLink
from perception.camera import CameraMount

if TYPE_CHECKING:
    from autonomy.config import AppConfig


class DryLink(CommandLink):
    """Takes every command, sends nothing, and keeps the mode and armed state the commands would give."""

    def __init__(self, clock: Callable[[], float], gimbal: bool) -> None:
        super().__init__(clock)
        self.mode: str | None = None
        self.armed: bool | None = None
        self._gimbal = gimbal

    async def _arm(self) -> bool:
        self.armed = True
        return True

    async def _offboard_start(self) -> bool:
        self.mode = "OFFBOARD"
        return True

    async def _setpoint(self, setpoint: Setpoint) -> bool:
        return True

    async def _offboard_stop(self) -> bool:
        self.mode = "HOLD"
        return True

    async def _hold(self) -> bool:
        self.mode = "HOLD"
        return True

    async def _land(self) -> bool:
        self.mode = "LAND"
        return True

    async def _find_gimbal(self) -> int | None:
        return 0 if self._gimbal else None

    async def _take_gimbal(self, gimbal_id: int) -> bool:
        return True

    async def _gimbal_angles(self, pitch_deg: float, yaw_deg: float) -> bool:
        return True

    async def _gimbal_roi(self, lat_deg: float, lon_deg: float, alt_amsl_m: float) -> bool:
        return True

    async def hears_us(self) -> bool:
        return True

    async def status_text(self, text: str, severity: str = "info") -> bool:
        return True


class RecordedFeed:
    """The recording as app telemetry: ``state_at(t)`` is the recording at ``t + offset_s``, on the app clock."""

    def __init__(
        self, source: TimedTelemetry, link: DryLink, clock: Callable[[], float], offset_s: float = 0.0
    ) -> None:
        self.source = source
        self.link = link
        self.clock = clock
        self.offset_s = offset_s

    async def start(self) -> "RecordedFeed":
        return self

    async def stop(self) -> None:
        return None

    async def wait_for_position(self, timeout_s: float = 5.0) -> VehicleState:
        return self.latest()

    def latest(self) -> VehicleState:
        return self.state_at(self.clock())

    def state_at(self, time_s: float) -> VehicleState:
        state = self.source.state_at(time_s + self.offset_s)
        link = self.link
        return dataclasses.replace(
            state,
            time_s=time_s,
            flight_mode=state.flight_mode if link.mode is None else link.mode,
            armed=state.armed if link.armed is None else link.armed,
        )


class _NoGcs:
    """A replay has no ground station to tell."""

    def send(self, message: mavlink.MAVLink_message) -> bool:
        return False


def dry_vehicle(source: TimedTelemetry, offset_s: float = 0.0):
    """An opener (autonomy.app.vehicle) for the recording ``source``; home is the ground below its first state."""

    @contextlib.asynccontextmanager
    async def opener(config: AppConfig, clock: Callable[[], float]) -> AsyncIterator[VehicleSession]:
        link = DryLink(clock, gimbal=config.camera.mount is CameraMount.GIMBAL)
        feed = RecordedFeed(source, link, clock, offset_s)
        first = feed.latest()

        async def home(state: VehicleState) -> LocalFrame:
            return ground_below(first)

        yield VehicleSession(link, feed, _NoGcs(), home)

    return opener
