"""Checks of the vehicle over the MAVLink link, through real MAVSDK: heartbeat, GPS, home, battery, gimbal, RTL
altitude, GPS time."""

from __future__ import annotations

import asyncio
import math
import time
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass

from mavsdk.asyncio import Autopilot, ComponentType, Configuration, Mavsdk, MavsdkConnectionError, System
from mavsdk.asyncio.plugins.gimbal import GimbalAsync
from mavsdk.asyncio.plugins.param import ParamAsync, ParamError, ParamResult
from mavsdk.asyncio.plugins.telemetry import FixType, TelemetryAsync

from autonomy.geo import LocalFrame
from autonomy.preflight.config import PreflightConfig
from autonomy.preflight.result import CheckResult
from autonomy.security import SecurityConfig, SigningKeyError, mavlink_endpoint
from autonomy.standoff import StandoffConfig

VEHICLE_CHECKS = ("heartbeat", "gps", "home", "battery", "gimbal", "rtl")


@dataclass(frozen=True)
class _ReturnAltitude:
    param: str
    unit: str
    metres_per_unit: float


# The height RTL climbs to (if lower) before flying home. ArduPilot keeps it in centimetres.
_RTL_ALTITUDE = {
    Autopilot.PX4: _ReturnAltitude("RTL_RETURN_ALT", "m", 1.0),
    Autopilot.ARDUPILOT: _ReturnAltitude("RTL_ALT", "cm", 0.01),
}


@dataclass(frozen=True)
class VehicleReport:
    results: tuple[CheckResult, ...]
    gps_unix_s: float | None  # UTC from the autopilot's GPS, for the clock check
    home: LocalFrame | None  # the vehicle's home position, for the mission-plan check


async def check_vehicle(
    url: str, security: SecurityConfig, limits: PreflightConfig, standoff: StandoffConfig
) -> VehicleReport:
    """Connect to ``url`` (through the signing proxy when signing is on) and check what the vehicle reports."""
    try:
        with mavlink_endpoint(url, security) as (mavsdk_url, _proxy):
            return await _check_through(mavsdk_url, url, limits, standoff)
    except (SigningKeyError, MavsdkConnectionError, OSError, ValueError) as exc:
        return VehicleReport(_all_failed(f"{url}: cannot open the link ({exc})"), None, None)


async def _check_through(mavsdk_url: str, url: str, limits: PreflightConfig, standoff: StandoffConfig) -> VehicleReport:
    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.COMPANION_COMPUTER))
    try:
        await mavsdk.add_any_connection(mavsdk_url)
        started = time.monotonic()
        system = await mavsdk.first_autopilot(timeout_s=limits.connect_timeout_s)
        if system is None:
            return VehicleReport(
                _all_failed(f"no autopilot heartbeat on {url} within {limits.connect_timeout_s:g} s"), None, None
            )
        heartbeat = CheckResult.passed(
            "heartbeat", f"autopilot heard on {url} after {time.monotonic() - started:.1f} s"
        )
        telemetry = TelemetryAsync(system)
        timeout = limits.telemetry_timeout_s
        gps, (home, frame), battery, gimbal, rtl, gps_time = await asyncio.gather(
            _gps(telemetry, limits, timeout),
            _home(telemetry, timeout),
            _battery(telemetry, limits, timeout),
            _gimbal(GimbalAsync(system), limits, timeout),
            _rtl(system, standoff),
            _first(telemetry.subscribe_unix_epoch_time(), lambda us: us > 0, timeout),
        )
        gps_unix_s = gps_time[0] / 1e6 if gps_time[1] else None
        return VehicleReport((heartbeat, gps, home, battery, gimbal, rtl), gps_unix_s, frame)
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


async def _home(telemetry: TelemetryAsync, timeout_s: float) -> tuple[CheckResult, LocalFrame | None]:
    def good(home) -> bool:
        return (
            math.isfinite(home.latitude_deg)
            and math.isfinite(home.longitude_deg)
            and (home.latitude_deg, home.longitude_deg) != (0.0, 0.0)
        )

    home, ok = await _first(telemetry.subscribe_home(), good, timeout_s)
    if not ok:
        return CheckResult.failed("home", f"no home position within {timeout_s:g} s"), None
    passed = CheckResult.passed(
        "home", f"{home.latitude_deg:.6f}, {home.longitude_deg:.6f}, {home.absolute_altitude_m:.1f} m AMSL"
    )
    # The plan check compares horizontal positions only, so a home without an altitude still places the profile.
    altitude = home.absolute_altitude_m if math.isfinite(home.absolute_altitude_m) else 0.0
    return passed, LocalFrame(home.latitude_deg, home.longitude_deg, altitude)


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
    return CheckResult.passed(
        "gimbal",
        f"{len(listing.gimbals)} gimbal(s); first id {first.gimbal_id} "
        f"({first.vendor_name} {first.model_name})".replace("  ", " "),
    )


async def _rtl(system: System, standoff: StandoffConfig) -> CheckResult:
    """The autopilot's return altitude against the governor's floor.

    RTL is flown by the autopilot alone, without the governor, so it must climb to at least the height the
    governor keeps the mission at: ``min_agl_m`` plus the same ``margin_m`` the governor holds above it.
    """
    autopilot = await system.autopilot_type()
    spec = _RTL_ALTITUDE.get(autopilot)
    if spec is None:
        return CheckResult.warned("rtl", f"autopilot type {autopilot.name}: no known RTL altitude parameter to check")
    try:
        raw = await _read_param(ParamAsync(system), spec.param)
    except ParamError as exc:
        return CheckResult.failed("rtl", f"cannot read {spec.param}: {ParamResult(exc.result).name}")
    metres = raw * spec.metres_per_unit
    floor = standoff.min_agl_m + standoff.margin_m
    value = f"{spec.param} {raw:g} {spec.unit}" + ("" if spec.unit == "m" else f" ({metres:g} m)")
    if metres < floor:
        return CheckResult.failed(
            "rtl",
            f"{value}: a return-to-launch would fly below {floor:g} m AGL (standoff.min_agl_m "
            f"{standoff.min_agl_m:g} + margin_m {standoff.margin_m:g}); set it to at least "
            f"{floor / spec.metres_per_unit:g} {spec.unit}",
        )
    return CheckResult.passed("rtl", f"{value}, at or above {floor:g} m AGL")


async def _read_param(params: ParamAsync, name: str) -> float:
    """A parameter's value, whether the autopilot stores it as a float or an integer."""
    try:
        return float(await params.get_param_float(name))
    except ParamError as exc:
        if exc.result != ParamResult.WRONG_TYPE:
            raise
    return float(await params.get_param_int(name))


def _all_failed(reason: str) -> tuple[CheckResult, ...]:
    return tuple(
        CheckResult.failed(name, reason if name == "heartbeat" else "no vehicle link") for name in VEHICLE_CHECKS
    )
