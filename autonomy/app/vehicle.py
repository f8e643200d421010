"""The vehicle an App flies: a MAVLink autopilot reached through MAVSDK, or a replay's recorded one.

An opener is an async context manager factory ``opener(config, clock)`` that yields a
:class:`VehicleSession`; the app flies the session and the opener tears the link down
after the app's own shutdown (hold, flush). :func:`mavlink_vehicle` is the live one
(``wildlive run``, ``wildlive demo``); ``autonomy.replay`` has the dry one.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
from collections.abc import AsyncIterator, Awaitable, Callable
from contextlib import AbstractAsyncContextManager
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

from autonomy.gcs import MavsdkDirectSender, MessageSender, ProxySender
from autonomy.geo import LocalFrame
from autonomy.security import mavlink_endpoint
from autonomy.telemetry import MavsdkTelemetry
from autonomy.types import VehicleState
from autonomy.vehicle_link import CommandLink, LinkError, VehicleLink
from perception.camera import CameraMount

if TYPE_CHECKING:
    from autonomy.config import AppConfig

log = logging.getLogger(__name__)


class Telemetry(Protocol):
    async def start(self) -> object: ...

    async def stop(self) -> None: ...

    async def wait_for_position(self, timeout_s: float = 5.0) -> VehicleState: ...

    def latest(self) -> VehicleState: ...

    def state_at(self, time_s: float) -> VehicleState: ...


@dataclass
class VehicleSession:
    """What the app needs of a vehicle: a command link, telemetry, a GCS sender and where home is."""

    link: CommandLink
    telemetry: Telemetry
    gcs_sender: MessageSender
    home: Callable[[VehicleState], Awaitable[LocalFrame]]
    signed: bool = False


VehicleOpener = Callable[["AppConfig", Callable[[], float]], AbstractAsyncContextManager[VehicleSession]]


@contextlib.asynccontextmanager
async def mavlink_vehicle(config: AppConfig, clock: Callable[[], float]) -> AsyncIterator[VehicleSession]:
    """The autopilot on ``app.mavlink_url`` through MAVSDK, signed through the relay when configured.

    Raises LinkError when the vehicle cannot be reached, or the signed endpoint cannot be opened
    (a bad key file, a URL the signing relay cannot serve, the port taken).
    """
    cfg = config.app
    url = cfg.mavlink_url
    with contextlib.ExitStack() as stack:
        try:
            mavsdk_url, proxy = stack.enter_context(mavlink_endpoint(url, config.security))
        except (ValueError, OSError) as exc:  # SigningKeyError is a ValueError naming the key file
            raise LinkError(f"{url}: cannot open the signed MAVLink endpoint ({exc})") from exc
        try:
            link, mavsdk = await VehicleLink.connect(
                mavsdk_url, cfg.connect_timeout_s, command_timeout_s=cfg.command_timeout_s, clock=clock
            )
        except LinkError as exc:
            if proxy is None:
                raise
            raise LinkError(
                f"{url} (signed, relayed to MAVSDK on {mavsdk_url}): {exc}; "
                f"{proxy.rejected} packets dropped for a missing or wrong signature"
            ) from exc
        sender: MessageSender | None = None
        try:
            sender = (
                ProxySender(proxy, await link.system.get_system_id(), config.gcs.component_id)
                if proxy is not None
                else MavsdkDirectSender(link.system)
            )
            telemetry = MavsdkTelemetry(
                link.system,
                stale_after_s=config.failsafe.telemetry_stale_s,
                gimbal=config.camera.mount is CameraMount.GIMBAL,
                gimbal_stale_after_s=config.failsafe.gimbal_stale_s,
                clock=clock,
            )

            async def home(state: VehicleState) -> LocalFrame:
                return await _home(link, state, cfg.command_timeout_s)

            yield VehicleSession(link, telemetry, sender, home, signed=proxy is not None)
        finally:
            if isinstance(sender, MavsdkDirectSender):
                with contextlib.suppress(asyncio.TimeoutError):
                    await asyncio.wait_for(sender.drain(), cfg.command_timeout_s)
            await link.close()
            mavsdk.destroy()


async def _home(link: VehicleLink, state: VehicleState, timeout_s: float) -> LocalFrame:
    async def first_home():
        async for home in link.telemetry.subscribe_home():
            if all(math.isfinite(v) for v in (home.latitude_deg, home.longitude_deg, home.absolute_altitude_m)):
                return LocalFrame(home.latitude_deg, home.longitude_deg, home.absolute_altitude_m)

    try:
        return await asyncio.wait_for(first_home(), timeout_s)
    except asyncio.TimeoutError:
        log.warning("no HOME_POSITION heard: taking home as the ground under the vehicle now")
        return ground_below(state)


def ground_below(state: VehicleState) -> LocalFrame:
    """Home as the ground under the vehicle in ``state``."""
    return LocalFrame(state.lat_deg, state.lon_deg, state.alt_amsl_m - state.alt_rel_m)
