"""Commanding the vehicle: offboard setpoints, gimbal, modes, STATUSTEXT; through MAVSDK 4.x or recorded only.

Only governed setpoints reach :meth:`CommandLink.send_setpoint` (the app takes
them from the SafetyGovernor). The link records when each one went out while
offboard was active, so the largest gap in the setpoint stream can be
reported, and hands every command to ``on_command`` (the run's commands.jsonl).
:class:`VehicleLink` sends through MAVSDK; a replay's dry link (autonomy.replay)
sends nothing. Every MAVSDK call that waits for the vehicle has a timeout, so a
silent vehicle never blocks the app; a failed command is logged and reported
as False, never raised into the control loop.

Connection URLs are MAVSDK's: ``udpin://0.0.0.0:14540`` (listen, as for PX4
SITL or a telemetry radio bridge), ``udpout://HOST:PORT``, ``tcpout://HOST:PORT``
and ``serial:///dev/ttyACM0:57600``.
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import Awaitable, Callable

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.gimbal import ControlMode, GimbalAsync, GimbalMode, SendMode
from mavsdk.asyncio.plugins.offboard import OffboardAsync, VelocityNedYaw
from mavsdk.asyncio.plugins.server_utility import ServerUtilityAsync, StatusTextType
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

from autonomy.gimbal import GimbalCommand, GimbalMode as PointingMode
from autonomy.outputs.commands import CommandKind, CommandRecord, setpoint_fields
from autonomy.types import Setpoint, SetpointKind

log = logging.getLogger(__name__)

_STATUSTEXT_TYPES = {
    "info": StatusTextType.INFO,
    "notice": StatusTextType.NOTICE,
    "warning": StatusTextType.WARNING,
    "critical": StatusTextType.CRITICAL,
}


class LinkError(RuntimeError):
    """The vehicle could not be reached; the message names the URL."""


class SetpointStream:
    """Times of the setpoints sent while offboard was active, and the largest gap between two."""

    def __init__(self) -> None:
        self.count = 0
        self.max_gap_s = 0.0
        self._last_s: float | None = None

    def record(self, time_s: float) -> None:
        if self._last_s is not None:
            self.max_gap_s = max(self.max_gap_s, time_s - self._last_s)
        self._last_s = time_s
        self.count += 1

    def pause(self) -> None:
        """Offboard ended: the next setpoint starts a new stream."""
        self._last_s = None


class CommandLink:
    """The app's side of a vehicle link: offboard state, the setpoint stream and the command record.

    Subclasses provide the transport (the ``_`` methods, each True when the vehicle took the command).
    """

    def __init__(self, clock: Callable[[], float] = time.monotonic) -> None:
        self._clock = clock
        self.offboard_active = False
        self.stream = SetpointStream()
        self.gimbal_id: int | None = None
        self.on_command: Callable[[CommandRecord], None] | None = None

    async def close(self, timeout_s: float = 10.0) -> None:
        """Let commands still in flight finish."""

    async def arm(self) -> bool:
        return await self._mode("arm", self._arm())

    async def start_offboard(
        self, first: Setpoint, proposed: Setpoint | None = None, action: str = "pass", reasons: tuple[str, ...] = ()
    ) -> bool:
        """Enter offboard with ``first`` as the initial setpoint (the autopilot needs one before start)."""
        await self.send_setpoint(first, proposed, action, reasons, record=False)
        if not await self._mode("offboard", self._offboard_start()):
            return False
        self.offboard_active = True
        self.stream.record(self._clock())
        return True

    async def send_setpoint(
        self,
        setpoint: Setpoint,
        proposed: Setpoint | None = None,
        action: str = "pass",
        reasons: tuple[str, ...] = (),
        record: bool = True,
    ) -> None:
        """Send ``setpoint``, the governed form of ``proposed`` (itself when not given), as the governor decided."""
        if setpoint.kind is not SetpointKind.VELOCITY_NED:
            raise ValueError(f"the governor sends velocity setpoints only, got {setpoint.kind.value}")
        accepted = await self._issue(
            CommandKind.SETPOINT,
            setpoint_fields(proposed or setpoint),
            setpoint_fields(setpoint),
            self._setpoint(setpoint),
            action,
            reasons,
        )
        if accepted and record and self.offboard_active:
            self.stream.record(self._clock())

    async def stop_offboard(self) -> bool:
        """Leave offboard (the autopilot holds); True when the vehicle acknowledged."""
        if not self.offboard_active:
            return True
        self.offboard_active = False
        self.stream.pause()
        return await self._mode("offboard_stop", self._offboard_stop())

    def offboard_lost(self) -> None:
        """The autopilot left offboard on its own (failsafe or pilot): stop counting the stream."""
        self.offboard_active = False
        self.stream.pause()

    async def hold(self) -> bool:
        return await self._mode("hold", self._hold())

    async def land(self) -> bool:
        return await self._mode("land", self._land())

    async def take_gimbal(self) -> bool:
        """Find the first gimbal and take primary control of it."""
        self.gimbal_id = await self._find_gimbal()
        if self.gimbal_id is None:
            log.warning("no gimbal found: the camera will not be pointed")
            return False
        return await self._mode("gimbal_primary", self._take_gimbal(self.gimbal_id))

    async def point_gimbal(self, command: GimbalCommand) -> bool:
        if self.gimbal_id is None:
            return False
        if command.mode is PointingMode.ROI:
            target = {
                "mode": "roi",
                "lat_deg": command.target_lat_deg,
                "lon_deg": command.target_lon_deg,
                "alt_amsl_m": command.target_alt_amsl_m,
            }
            call = self._gimbal_roi(command.target_lat_deg, command.target_lon_deg, command.target_alt_amsl_m)
        else:
            target = {"mode": "angles", "pitch_deg": command.pitch_deg, "yaw_deg": command.yaw_deg}
            call = self._gimbal_angles(command.pitch_deg, command.yaw_deg)
        return await self._issue(CommandKind.GIMBAL, target, target, call)

    async def point_gimbal_at(self, pitch_deg: float, yaw_deg: float) -> bool:
        """Earth-frame pitch and yaw (yaw from north), e.g. the search gaze."""
        if self.gimbal_id is None:
            return False
        target = {"mode": "angles", "pitch_deg": round(pitch_deg, 3), "yaw_deg": round(yaw_deg, 3)}
        return await self._issue(CommandKind.GIMBAL, target, target, self._gimbal_angles(pitch_deg, yaw_deg))

    async def hears_us(self) -> bool:
        """Whether the autopilot answers a request now: False when our messages no longer reach it."""
        raise NotImplementedError

    async def status_text(self, text: str, severity: str = "info") -> bool:
        """Send a STATUSTEXT to the GCS (MAVLink limits it to 50 characters)."""
        raise NotImplementedError

    async def _mode(self, mode: str, call: Awaitable[bool]) -> bool:
        return await self._issue(CommandKind.MODE, {"mode": mode}, {"mode": mode}, call)

    async def _issue(
        self,
        kind: CommandKind,
        proposed: dict,
        governed: dict,
        call: Awaitable[bool],
        action: str = "pass",
        reasons: tuple[str, ...] = (),
    ) -> bool:
        """Run ``call`` (the transport sending one command) and record the command once it is settled.

        A command already handed to the transport goes out even when the caller is cancelled
        meanwhile (the control task at shutdown): it is still awaited, within the transport's own
        timeout, and recorded, so commands.jsonl holds everything the vehicle may have received.
        """
        sending = asyncio.ensure_future(call)
        try:
            accepted = await asyncio.shield(sending)
        except asyncio.CancelledError:
            accepted = await sending
            self._record(kind, proposed, governed, accepted, action, reasons)
            raise
        self._record(kind, proposed, governed, accepted, action, reasons)
        return accepted

    def _record(
        self,
        kind: CommandKind,
        proposed: dict,
        governed: dict,
        accepted: bool,
        action: str = "pass",
        reasons: tuple[str, ...] = (),
    ) -> None:
        if self.on_command is not None:
            self.on_command(CommandRecord(self._clock(), kind, proposed, governed, action, reasons, accepted))

    async def _arm(self) -> bool:
        raise NotImplementedError

    async def _offboard_start(self) -> bool:
        raise NotImplementedError

    async def _setpoint(self, setpoint: Setpoint) -> bool:
        raise NotImplementedError

    async def _offboard_stop(self) -> bool:
        raise NotImplementedError

    async def _hold(self) -> bool:
        raise NotImplementedError

    async def _land(self) -> bool:
        raise NotImplementedError

    async def _find_gimbal(self) -> int | None:
        raise NotImplementedError

    async def _take_gimbal(self, gimbal_id: int) -> bool:
        raise NotImplementedError

    async def _gimbal_angles(self, pitch_deg: float, yaw_deg: float) -> bool:
        raise NotImplementedError

    async def _gimbal_roi(self, lat_deg: float, lon_deg: float, alt_amsl_m: float) -> bool:
        raise NotImplementedError


class VehicleLink(CommandLink):
    """One vehicle reached over MAVLink through MAVSDK: offboard, actions, gimbal and GCS messages."""

    def __init__(self, system, command_timeout_s: float = 3.0, clock: Callable[[], float] = time.monotonic) -> None:
        super().__init__(clock)
        self.system = system
        self.command_timeout_s = command_timeout_s
        self.action = ActionAsync(system)
        self.offboard = OffboardAsync(system)
        self.gimbal = GimbalAsync(system)
        self.telemetry = TelemetryAsync(system)
        self._server = ServerUtilityAsync(system)
        self._pending: set[asyncio.Future] = set()

    @classmethod
    async def connect(cls, url: str, timeout_s: float = 10.0, **kwargs) -> tuple["VehicleLink", Mavsdk]:
        """Connect to the first autopilot on ``url``; the caller destroys the returned Mavsdk."""
        mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.COMPANION_COMPUTER))
        try:
            await mavsdk.add_any_connection(url)
            system = await mavsdk.first_autopilot(timeout_s=timeout_s)
        except Exception as exc:
            mavsdk.destroy()
            raise LinkError(f"{url}: cannot connect ({exc})") from exc
        if system is None:
            mavsdk.destroy()
            raise LinkError(f"{url}: no autopilot heard within {timeout_s:.0f} s")
        return cls(system, **kwargs), mavsdk

    async def _call(self, what: str, coroutine) -> bool:
        # A MAVSDK call runs on in a worker thread after we stop waiting for it; it is kept
        # so that close() can let it finish before the Mavsdk instance is destroyed under it.
        task = asyncio.ensure_future(coroutine)
        self._pending.add(task)
        task.add_done_callback(self._settled)
        # asyncio.wait, not wait_for: Python 3.11's wait_for drops a cancellation that arrives as the
        # call completes, and a control task that swallowed its cancellation would keep a stopping
        # app's TaskGroup (and SIGTERM) waiting for ever.
        done, _ = await asyncio.wait({task}, timeout=self.command_timeout_s)
        if not done:
            log.warning("%s failed: no answer within %.1f s", what, self.command_timeout_s)
            return False
        if task.exception() is not None:  # MAVSDK raises one error class per plugin; any failure is reported alike
            exc = task.exception()
            log.warning("%s failed: %s", what, exc or type(exc).__name__)
            return False
        return True

    def _settled(self, task: asyncio.Future) -> None:
        self._pending.discard(task)
        if not task.cancelled():
            task.exception()  # retrieved here: a late failure was already logged as a timeout

    async def close(self, timeout_s: float = 10.0) -> None:
        """Wait for commands still running inside MAVSDK (each ends at MAVSDK's own timeout)."""
        if self._pending:
            await asyncio.wait(set(self._pending), timeout=timeout_s)

    async def _arm(self) -> bool:
        return await self._call("arm", self.action.arm())

    async def _offboard_start(self) -> bool:
        return await self._call("offboard start", self.offboard.start())

    async def _setpoint(self, setpoint: Setpoint) -> bool:
        command = VelocityNedYaw(setpoint.north, setpoint.east, setpoint.down, setpoint.yaw_deg)
        return await self._call("setpoint", self.offboard.set_velocity_ned(command))

    async def _offboard_stop(self) -> bool:
        return await self._call("offboard stop", self.offboard.stop())

    async def _hold(self) -> bool:
        return await self._call("hold", self.action.hold())

    async def _land(self) -> bool:
        return await self._call("land", self.action.land())

    async def hears_us(self) -> bool:
        """Telemetry arriving proves only the downlink; a parameter read needs the uplink too."""
        return await self._call("uplink check", self.action.get_return_to_launch_altitude())

    async def _find_gimbal(self) -> int | None:
        async def first_gimbal():
            async for listing in self.gimbal.subscribe_gimbal_list():
                if listing.gimbals:
                    return listing.gimbals[0].gimbal_id

        try:
            return await asyncio.wait_for(first_gimbal(), self.command_timeout_s)
        except asyncio.TimeoutError:
            return None

    async def _take_gimbal(self, gimbal_id: int) -> bool:
        return await self._call("gimbal take control", self.gimbal.take_control(gimbal_id, ControlMode.PRIMARY))

    async def _gimbal_angles(self, pitch_deg: float, yaw_deg: float) -> bool:
        return await self._call(
            "gimbal angles",
            self.gimbal.set_angles(self.gimbal_id, 0.0, pitch_deg, yaw_deg, GimbalMode.YAW_LOCK, SendMode.STREAM),
        )

    async def _gimbal_roi(self, lat_deg: float, lon_deg: float, alt_amsl_m: float) -> bool:
        return await self._call(
            "gimbal roi", self.gimbal.set_roi_location(self.gimbal_id, lat_deg, lon_deg, alt_amsl_m)
        )

    async def status_text(self, text: str, severity: str = "info") -> bool:
        return await self._call("statustext", self._server.send_status_text(_STATUSTEXT_TYPES[severity], text[:50]))
