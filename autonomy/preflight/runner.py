"""Every preflight check in the order a field team reads them."""

from __future__ import annotations

import asyncio
from pathlib import Path

from autonomy.config import AppConfig
from autonomy.preflight.camera import check_frame_size, probe_camera
from autonomy.preflight.local import check_camera, check_clock, check_config, check_disk, check_model, check_signing
from autonomy.preflight.plan import check_plan
from autonomy.preflight.result import PreflightReport
from autonomy.preflight.vehicle import check_vehicle


async def run_preflight_async(config_path: Path | str, config: AppConfig | None = None) -> PreflightReport:
    """All checks for the configuration in ``config_path``; an invalid configuration stops at the first row.

    ``config``, when given, is that file already loaded with command-line overrides (``wildlive run``).
    """
    config_result, config, profile = check_config(config_path, config)
    if config is None:
        return PreflightReport((config_result,))
    camera = probe_camera(config.app.source, config.preflight.camera_timeout_s)
    local = [
        config_result,
        check_signing(config),
        check_model(config),
        check_camera(config, camera),
        check_frame_size(config.camera, camera),
        check_disk(config, profile),
    ]
    vehicle = await check_vehicle(config.app.mavlink_url, config.security, config.preflight, config.standoff)
    plan = check_plan(profile, config.standoff, vehicle.home)
    clock = check_clock(vehicle.gps_unix_s, config.preflight.max_clock_skew_s)
    return PreflightReport((*local, *vehicle.results, plan, clock))


def run_preflight(config_path: Path | str, config: AppConfig | None = None) -> PreflightReport:
    """:func:`run_preflight_async` from synchronous code (no event loop running)."""
    return asyncio.run(run_preflight_async(config_path, config))
