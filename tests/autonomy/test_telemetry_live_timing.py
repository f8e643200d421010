"""MavsdkTelemetry.state_at(t) describes the vehicle at t: real MAVSDK 4.x against the simulated vehicle.

A frame is geotagged with ``state_at(capture time)``, so a gimbal attitude that
is older than the instant asked for puts the animal where the camera pointed
before. The truth is sampled from the vehicle as each simulation step
publishes it, stamped with the clock the telemetry uses.
"""

from __future__ import annotations

import asyncio
import statistics
import threading
import time

import pytest
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.gimbal import ControlMode, GimbalAsync, GimbalMode, SendMode

from autonomy.telemetry import MavsdkTelemetry
from sim.vehicle import SimVehicle
from tests.autonomy.test_telemetry_live import _until, free_udp_port

SLEW_DPS = 60.0  # the simulated gimbal's default SIM_GMB_SLEW
SWEEP_DEG = (-90.0, -20.0)


class TruthSampler:
    """Each new truth the vehicle publishes, with the monotonic time it was first seen."""

    def __init__(self, vehicle: SimVehicle) -> None:
        self.vehicle = vehicle
        self.samples: list[tuple[float, float]] = []  # (time, true gimbal pitch)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self) -> "TruthSampler":
        self._thread.start()
        return self

    def __exit__(self, *_exc: object) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)

    def _run(self) -> None:
        last_step = None
        while not self._stop.is_set():
            truth = self.vehicle.truth()
            if truth.time_s != last_step:
                self.samples.append((time.monotonic(), truth.gimbal_pitch))
                last_step = truth.time_s
            time.sleep(0.001)


def test_gimbal_pitch_at_an_instant_is_the_one_the_gimbal_had_then_while_it_slews():
    async def scenario():
        port = free_udp_port()
        vehicle = SimVehicle(flavour="px4", target=f"udp://127.0.0.1:{port}", gimbal=True).start()
        mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.COMPANION_COMPUTER))
        try:
            await mavsdk.add_any_connection(f"udpin://127.0.0.1:{port}")
            system = await mavsdk.first_autopilot(timeout_s=5.0)
            assert system is not None
            gimbal = GimbalAsync(system)
            async for listed in gimbal.subscribe_gimbal_list():
                if listed.gimbals:
                    gimbal_id = listed.gimbals[0].gimbal_id
                    break
            await gimbal.take_control(gimbal_id, ControlMode.PRIMARY)
            async with MavsdkTelemetry(system, stale_after_s=1.0) as telemetry:
                await telemetry.wait_for_position(timeout_s=5.0)
                await _until(lambda: telemetry.latest().gimbal_pitch_deg == pytest.approx(SWEEP_DEG[0], abs=0.5), 5.0)
                with TruthSampler(vehicle) as truth:
                    for pitch in (SWEEP_DEG[1], SWEEP_DEG[0]):
                        await gimbal.set_angles(gimbal_id, 0.0, pitch, 0.0, GimbalMode.YAW_FOLLOW, SendMode.ONCE)
                        await asyncio.sleep((SWEEP_DEG[1] - SWEEP_DEG[0]) / SLEW_DPS + 0.4)
                await asyncio.sleep(0.2)  # the last samples' telemetry has arrived
                # While the gimbal slews (away from the sweep's ends, where it starts and stops between messages)
                errors = [
                    abs(telemetry.state_at(at).gimbal_pitch_deg - pitch)
                    for at, pitch in truth.samples
                    if SWEEP_DEG[0] + 10.0 < pitch < SWEEP_DEG[1] - 10.0
                ]
                return errors, [telemetry.state_at(at).gimbal_valid for at, _ in truth.samples]
        finally:
            mavsdk.destroy()
            vehicle.stop()

    errors, valid = asyncio.run(asyncio.wait_for(scenario(), 60.0))
    assert len(errors) >= 40, "the sweeps were sampled"
    median = statistics.median(errors)
    print(
        f"gimbal pitch error while slewing at {SLEW_DPS:.0f} deg/s: median {median:.2f} deg "
        f"({median / SLEW_DPS * 1000:.1f} ms), max {max(errors):.2f} deg over {len(errors)} samples"
    )
    # One 20 Hz message period late (the attitude that had arrived before the position it was recorded with)
    # is 3 degrees. Messages take about 2 ms to arrive here (0.1 degree), up to 7 ms on two loaded cores: 1.2
    # degrees is 20 ms.
    assert median <= 1.2
    assert all(valid), "a gimbal streaming at 20 Hz is never missing"
