"""Live telemetry from a vehicle through MAVSDK 4.x (asyncio API).

Each MAVSDK subscription runs as a task that folds its updates into the
current fields. Position, vehicle attitude and gimbal attitude each keep their
own history, stamped when their own message arrives, and ``state_at`` joins
the three interpolated at the instant asked for: the streams arrive one after
another (the simulated vehicle sends the attitudes just after the position of
the same step), so one state recorded per position update, holding whatever
attitude had arrived by then, described the camera of about 50 ms before
(3 degrees behind a gimbal slewing at 60 deg/s). Times are seconds of the
given clock (``time.monotonic`` by default) at arrival. A vehicle that stops
talking is reported stale once its position or attitude is older than
``stale_after_s``; MAVSDK keeps old values, so silence is only visible this way.
The gimbal attitude gets its own receive time: older than ``gimbal_stale_after_s``
(or never received) its angles are NaN and ``gimbal_valid`` is False, in
``latest()`` and in ``state_at`` (also for an instant between two gimbal
messages farther apart than that), so no geotag uses angles from a gimbal that
went quiet. ``gimbal=False`` (a fixed camera mount) does not listen for it.
"""

from __future__ import annotations

import asyncio
import dataclasses
import math
import time
from collections.abc import AsyncIterator, Callable

from mavsdk.asyncio.plugins.gimbal import GimbalAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

from autonomy.telemetry.base import StateHistory
from autonomy.telemetry.validation import RawFields, build_state
from autonomy.types import GimbalFrame, VehicleState

NAN = math.nan


class MavsdkTelemetry:
    def __init__(
        self,
        system,
        stale_after_s: float = 1.0,
        history_s: float = 120.0,
        gimbal: bool = True,
        clock: Callable[[], float] = time.monotonic,
        gimbal_stale_after_s: float = 1.0,
    ) -> None:
        if not stale_after_s > 0:
            raise ValueError(f"stale_after_s must be > 0, got {stale_after_s}")
        if not gimbal_stale_after_s > 0:
            raise ValueError(f"gimbal_stale_after_s must be > 0, got {gimbal_stale_after_s}")
        if not history_s > stale_after_s:
            raise ValueError(f"history_s must exceed stale_after_s, got {history_s}")
        self._system = system
        self._telemetry = TelemetryAsync(system)
        self._gimbal = GimbalAsync(system) if gimbal else None
        self.stale_after_s = stale_after_s
        self.gimbal_stale_after_s = gimbal_stale_after_s
        self.history_s = history_s
        self._clock = clock
        self._raw = RawFields(time_s=clock())
        self._position_s = -math.inf
        self._attitude_s = -math.inf
        self._gimbal_s = -math.inf
        self.history = StateHistory(max_gap_s=stale_after_s)
        self._attitude_history = StateHistory(max_gap_s=stale_after_s)
        self._gimbal_history = StateHistory(max_gap_s=gimbal_stale_after_s)
        self._tasks: list[asyncio.Task] = []
        self._first_position = asyncio.Event()

    async def start(self) -> "MavsdkTelemetry":
        if self._tasks:
            raise RuntimeError("telemetry already started")
        t = self._telemetry
        feeds = [
            (t.subscribe_position(), self._on_position),
            (t.subscribe_attitude_euler(), self._on_attitude),
            (t.subscribe_velocity_ned(), self._on_velocity),
            (t.subscribe_battery(), self._on_battery),
            (t.subscribe_flight_mode(), self._on_flight_mode),
            (t.subscribe_armed(), self._on_armed),
        ]
        if self._gimbal is not None:
            feeds.append((self._gimbal.subscribe_attitude(), self._on_gimbal))
        self._tasks = [asyncio.create_task(self._pump(feed, handler)) for feed, handler in feeds]
        return self

    async def stop(self) -> None:
        for task in self._tasks:
            task.cancel()
        await asyncio.gather(*self._tasks, return_exceptions=True)
        self._tasks = []

    async def __aenter__(self) -> "MavsdkTelemetry":
        return await self.start()

    async def __aexit__(self, *_exc: object) -> None:
        await self.stop()

    async def wait_for_position(self, timeout_s: float = 5.0) -> VehicleState:
        """The current state once a first position has arrived."""
        await asyncio.wait_for(self._first_position.wait(), timeout_s)
        return self.latest()

    def latest(self) -> VehicleState:
        """The newest fields, stale if position or attitude is older than stale_after_s."""
        now = self._clock()
        silent_s = now - min(self._position_s, self._attitude_s)
        return build_state(dataclasses.replace(self._fields(now), stale=silent_s > self.stale_after_s))

    def state_at(self, time_s: float) -> VehicleState:
        """The state at ``time_s``: position, attitude and gimbal each interpolated from its own messages."""
        state = self.history.state_at(time_s)
        if self._attitude_history:
            attitude = self._attitude_history.state_at(time_s)
            state = dataclasses.replace(
                state,
                roll_deg=attitude.roll_deg,
                pitch_deg=attitude.pitch_deg,
                yaw_deg=attitude.yaw_deg,
                attitude_valid=attitude.attitude_valid,
                stale=state.stale or attitude.stale,
            )
        if self._gimbal is not None:
            state = dataclasses.replace(state, **self._gimbal_fields_at(time_s))
        return state

    def _gimbal_fields_at(self, time_s: float) -> dict[str, object]:
        if self._gimbal_history:
            gimbal = self._gimbal_history.state_at(time_s)
            if gimbal.gimbal_valid and not gimbal.stale:
                return {
                    "gimbal_roll_deg": gimbal.gimbal_roll_deg,
                    "gimbal_pitch_deg": gimbal.gimbal_pitch_deg,
                    "gimbal_yaw_deg": gimbal.gimbal_yaw_deg,
                    "gimbal_frame": gimbal.gimbal_frame,
                    "gimbal_valid": True,
                }
        return {"gimbal_roll_deg": NAN, "gimbal_pitch_deg": NAN, "gimbal_yaw_deg": NAN, "gimbal_valid": False}

    async def _pump(self, feed: AsyncIterator, handler: Callable[[object], None]) -> None:
        async for update in feed:
            handler(update)

    def _fields(self, now: float) -> RawFields:
        """The current fields at ``now``, with the gimbal angles dropped once they are too old to use."""
        raw = dataclasses.replace(self._raw, time_s=now)
        if now - self._gimbal_s > self.gimbal_stale_after_s:
            raw = dataclasses.replace(raw, gimbal_roll_deg=NAN, gimbal_pitch_deg=NAN, gimbal_yaw_deg=NAN)
        return raw

    def _update(self, **fields: object) -> None:
        self._raw = dataclasses.replace(self._raw, **fields)

    def _record(self, history: StateHistory, now: float) -> None:
        """Add the current fields to ``history`` at ``now``, the arrival of the message that history follows."""
        history.append(build_state(self._fields(now)))
        history.drop_before(now - self.history_s)

    def _on_position(self, position) -> None:
        now = self._clock()
        self._position_s = now
        self._update(
            lat_deg=position.latitude_deg,
            lon_deg=position.longitude_deg,
            alt_amsl_m=position.absolute_altitude_m,
            alt_rel_m=position.relative_altitude_m,
        )
        self._record(self.history, now)
        self._first_position.set()

    def _on_attitude(self, euler) -> None:
        self._attitude_s = self._clock()
        self._update(roll_deg=euler.roll_deg, pitch_deg=euler.pitch_deg, yaw_deg=euler.yaw_deg)
        self._record(self._attitude_history, self._attitude_s)

    def _on_velocity(self, velocity) -> None:
        self._update(vel_ned_mps=(velocity.north_m_s, velocity.east_m_s, velocity.down_m_s))

    def _on_battery(self, battery) -> None:
        self._update(battery_pct=battery.remaining_percent)

    def _on_flight_mode(self, mode) -> None:
        self._update(flight_mode=mode.name)

    def _on_armed(self, armed: bool) -> None:
        self._update(armed=bool(armed))

    def _on_gimbal(self, attitude) -> None:
        self._gimbal_s = self._clock()
        north = attitude.euler_angle_north
        self._update(
            gimbal_roll_deg=north.roll_deg,
            gimbal_pitch_deg=north.pitch_deg,
            gimbal_yaw_deg=north.yaw_deg,
            gimbal_frame=GimbalFrame.EARTH,
        )
        self._record(self._gimbal_history, self._gimbal_s)
