"""Checks of the vehicle over the MAVLink link, through real MAVSDK: heartbeat, GPS, home, battery, gimbal, GPS time."""

from __future__ import annotations

import asyncio
import math
import time
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk, MavsdkConnectionError
from mavsdk.asyncio.plugins.gimbal import GimbalAsync
from mavsdk.asyncio.plugins.telemetry import FixType, TelemetryAsync

from autonomy.preflight.config import PreflightConfig
from autonomy.preflight.result import CheckResult
from autonomy.security import SecurityConfig, SigningKeyError, mavlink_endpoint

VEHICLE_CHECKS = ("heartbeat", "gps", "home", "battery", "gimbal")


@dataclass(frozen=True)
class VehicleReport:
    results: tuple[CheckResult, ...]
    gps_unix_s: float | None  # UTC from the autopilot's GPS, for the clock check


async def check_vehicle(url: str, security: SecurityConfig, limits: PreflightConfig) -> VehicleReport:
    """Connect to ``url`` (through the signing proxy when signing is on) and check what the vehicle reports."""
    try:
        with mavlink_endpoint(url, security) as (mavsdk_url, _proxy):
            return await _check_through(mavsdk_url, url, limits)
    except (SigningKeyError, MavsdkConnectionError, OSError, ValueError) as exc:
        return VehicleReport(_all_failed(f"{url}: cannot open the link ({exc})"), None)


async def _check_through(mavsdk_url: str, url: str, limits: PreflightConfig) -> VehicleReport:
    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.COMPANION_COMPUTER))
    try:
        await mavsdk.add_any_connection(mavsdk_url)
        started = time.monotonic()
        system = await mavsdk.first_autopilot(timeout_s=limits.connect_timeout_s)
        if system is None:
            return VehicleReport(
                _all_failed(f"no autopilot heartbeat on {url} within {limits.connect_timeout_s:g} s"), None
            )
        heartbeat = CheckResult.passed("heartbeat", f"autopilot heard on {url} after {time.monotonic() - started:.1f} s")
        telemetry = TelemetryAsync(system)
        timeout = limits.telemetry_timeout_s
        gps, home, battery, gimbal, gps_time = await asyncio.gather(
            _gps(telemetry, limits, timeout),
            _home(telemetry, timeout),
            _battery(telemetry, limits, timeout),
            _gimbal(GimbalAsync(system), limits, timeout),
            _first(telemetry.subscribe_unix_epoch_time(), lambda us: us > 0, timeout),
        )
        gps_unix_s = gps_time[0] / 1e6 if gps_time[1] else None
        return VehicleReport((heartbeat, gps, home, battery, gimbal), gps_unix_s)
    finally:
        mavsdk.destroy()


async def _first(feed: AsyncIterator, good: Callable[[object], bool], timeout_s: float) -> tuple[object, bool]:
    """The first update that is ``good``, else the last one seen (None for none), and whether it was good."""
    last = None

    async def wait() -> object:
        nonlocal last
        async for update in feed:
            last = update
            if good(update):
                return update

    try:
        return await asyncio.wait_for(wait(), timeout_s), True
    except asyncio.TimeoutError:
        return last, False


async def _gps(telemetry: TelemetryAsync, limits: PreflightConfig, timeout_s: float) -> CheckResult:
    def good(info) -> bool:
        return info.fix_type >= FixType.FIX_3D and info.num_satellites >= limits.min_satellites

    info, ok = await _first(telemetry.subscribe_gps_info(), good, timeout_s)
    if info is None:
        return CheckResult.failed("gps", f"no GPS report within {timeout_s:g} s")
    reason = f"{FixType(info.fix_type).name}, {info.num_satellites} satellites"
    if not ok:
        return CheckResult.failed("gps", f"no 3D fix with {limits.min_satellites}+ satellites: {reason}")
    return CheckResult.passed("gps", reason)


async def _home(telemetry: TelemetryAsync, timeout_s: float) -> CheckResult:
    def good(home) -> bool:
        return math.isfinite(home.latitude_deg) and math.isfinite(home.longitude_deg) \
            and (home.latitude_deg, home.longitude_deg) != (0.0, 0.0)

    home, ok = await _first(telemetry.subscribe_home(), good, timeout_s)
    if not ok:
        return CheckResult.failed("home", f"no home position within {timeout_s:g} s")
    return CheckResult.passed(
        "home", f"{home.latitude_deg:.6f}, {home.longitude_deg:.6f}, {home.absolute_altitude_m:.1f} m AMSL"
    )


async def _battery(telemetry: TelemetryAsync, limits: PreflightConfig, timeout_s: float) -> CheckResult:
    battery, ok = await _first(telemetry.subscribe_battery(), lambda b: math.isfinite(b.remaining_percent), timeout_s)
    if not ok:
        return CheckResult.failed("battery", f"no battery level within {timeout_s:g} s")
    reason = f"{battery.remaining_percent:.0f} % at {battery.voltage_v:.1f} V"
    if battery.remaining_percent < limits.min_battery_pct:
        return CheckResult.failed("battery", f"{reason}, below {limits.min_battery_pct:g} %")
    return CheckResult.passed("battery", reason)


async def _gimbal(gimbal: GimbalAsync, limits: PreflightConfig, timeout_s: float) -> CheckResult:
    listing, ok = await _first(gimbal.subscribe_gimbal_list(), lambda g: bool(g.gimbals), timeout_s)
    if not ok:
        reason = f"no gimbal discovered within {timeout_s:g} s"
        return CheckResult.failed("gimbal", reason) if limits.require_gimbal else CheckResult.warned("gimbal", reason)
    first = listing.gimbals[0]
    return CheckResult.passed("gimbal", f"{len(listing.gimbals)} gimbal(s); first id {first.gimbal_id} "
                                        f"({first.vendor_name} {first.model_name})".replace("  ", " "))


def _all_failed(reason: str) -> tuple[CheckResult, ...]:
    return tuple(CheckResult.failed(name, reason if name == "heartbeat" else "no vehicle link")
                 for name in VEHICLE_CHECKS)
