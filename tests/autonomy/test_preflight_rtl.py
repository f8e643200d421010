"""Preflight reads the autopilot's RTL altitude from the simulated PX4 and ArduPilot and FAILs one below the floor."""

from __future__ import annotations

import asyncio

import pytest

from autonomy.preflight import CheckStatus
from autonomy.preflight.config import PreflightConfig
from autonomy.preflight.vehicle import check_vehicle
from autonomy.security import SecurityConfig
from autonomy.standoff import StandoffConfig
from sim.vehicle import SimVehicle
from tests.autonomy.test_preflight import FAST, free_udp_port

# flavour, parameter, its unit in metres
RETURN_ALTITUDE = {"px4": ("RTL_RETURN_ALT", 1.0), "ardupilot": ("RTL_ALT", 0.01)}


def rtl_result(port: int, standoff: StandoffConfig):
    report = asyncio.run(
        check_vehicle(f"udpin://127.0.0.1:{port}", SecurityConfig(), PreflightConfig(**FAST), standoff)
    )
    return next(r for r in report.results if r.name == "rtl")


@pytest.mark.parametrize("flavour", sorted(RETURN_ALTITUDE))
def test_return_altitude_below_the_standoff_floor_fails(flavour):
    param, metres_per_unit = RETURN_ALTITUDE[flavour]
    standoff = StandoffConfig()
    floor_m = standoff.min_agl_m + standoff.margin_m
    port = free_udp_port()
    vehicle = SimVehicle(flavour=flavour, target=f"udp://127.0.0.1:{port}", speedup=2.0)
    vehicle.set_param(param, (floor_m - 1.0) / metres_per_unit)
    vehicle.start()
    try:
        low = rtl_result(port, standoff)
        vehicle.set_param(param, floor_m / metres_per_unit)
        at_floor = rtl_result(port, standoff)
    finally:
        vehicle.stop()
    assert low.status is CheckStatus.FAIL, low.reason
    assert low.reason.startswith(f"{param} {(floor_m - 1.0) / metres_per_unit:g} ")
    assert f"below {floor_m:g} m AGL" in low.reason
    assert at_floor.status is CheckStatus.PASS, at_floor.reason


def test_default_simulated_return_altitudes_pass_the_default_floor():
    for flavour in sorted(RETURN_ALTITUDE):
        port = free_udp_port()
        vehicle = SimVehicle(flavour=flavour, target=f"udp://127.0.0.1:{port}", speedup=2.0).start()
        try:
            result = rtl_result(port, StandoffConfig())
        finally:
            vehicle.stop()
        assert result.status is CheckStatus.PASS, f"{flavour}: {result.reason}"


def test_ardupilot_centimetres_are_read_as_centimetres():
    # 15 m, ArduPilot's factory RTL_ALT: read as metres it would pass any floor.
    port = free_udp_port()
    vehicle = SimVehicle(flavour="ardupilot", target=f"udp://127.0.0.1:{port}", speedup=2.0)
    vehicle.set_param("RTL_ALT", 1500.0)
    vehicle.start()
    try:
        result = rtl_result(port, StandoffConfig())
    finally:
        vehicle.stop()
    assert result.status is CheckStatus.FAIL
    assert result.reason.startswith("RTL_ALT 1500 cm (15 m): a return-to-launch would fly below 65 m AGL")
    assert result.reason.endswith("set it to at least 6500 cm")
