"""FailsafeMonitor: hold on stalled perception or stale telemetry, RTL on low battery, recovery."""

from __future__ import annotations

import dataclasses

from autonomy.failsafe import (
    BATTERY_LOW,
    PERCEPTION_STALLED,
    TELEMETRY_STALE,
    FailsafeConfig,
    FailsafeMonitor,
)
from autonomy.types import VehicleState

GOOD = VehicleState(
    time_s=0.0, lat_deg=0.02, lon_deg=36.9, alt_amsl_m=1860.0, alt_rel_m=80.0,
    vel_ned_mps=(0.0, 0.0, 0.0), roll_deg=0.0, pitch_deg=0.0, yaw_deg=0.0, battery_pct=80.0,
)


def test_all_well_means_no_hold_and_geotagging():
    monitor = FailsafeMonitor(FailsafeConfig(), battery_reserve_pct=25.0)
    status, changes = monitor.update(10.0, GOOD, last_perception_s=9.8, started_s=0.0)
    assert not status.hold and status.geotag and not status.return_home
    assert changes == []


def test_perception_silence_beyond_limit_holds_until_a_result_arrives():
    monitor = FailsafeMonitor(FailsafeConfig(perception_stall_s=1.0))
    status, _ = monitor.update(10.9, GOOD, last_perception_s=10.0, started_s=0.0)
    assert not status.hold
    status, changes = monitor.update(11.1, GOOD, last_perception_s=10.0, started_s=0.0)
    assert status.hold and not status.geotag
    assert [(c.condition, c.active) for c in changes] == [(PERCEPTION_STALLED, True)]
    status, changes = monitor.update(11.3, GOOD, last_perception_s=11.25, started_s=0.0)
    assert not status.hold and status.geotag
    assert [(c.condition, c.active) for c in changes] == [(PERCEPTION_STALLED, False)]


def test_worker_failure_holds_at_once_and_clears_on_the_next_result():
    monitor = FailsafeMonitor()
    changes = monitor.perception_failed(5.0, "RuntimeError: boom")
    assert [(c.condition, c.active) for c in changes] == [(PERCEPTION_STALLED, True)]
    assert "boom" in changes[0].detail
    status, _ = monitor.update(5.1, GOOD, last_perception_s=4.9, started_s=0.0)
    assert status.hold, "a result older than the failure does not clear it"
    status, changes = monitor.update(5.6, GOOD, last_perception_s=5.5, started_s=0.0)
    assert not status.hold and [(c.condition, c.active) for c in changes] == [(PERCEPTION_STALLED, False)]


def test_stale_telemetry_holds_at_once_and_invalid_fields_after_the_limit():
    monitor = FailsafeMonitor(FailsafeConfig(telemetry_stale_s=1.0))
    stale = dataclasses.replace(GOOD, stale=True)
    status, changes = monitor.update(3.0, stale, last_perception_s=2.9, started_s=0.0)
    assert status.hold and [c.condition for c in changes] == [TELEMETRY_STALE]

    monitor = FailsafeMonitor(FailsafeConfig(telemetry_stale_s=1.0))
    invalid = dataclasses.replace(GOOD, position_valid=False)
    status, _ = monitor.update(3.0, invalid, last_perception_s=2.9, started_s=0.0)
    assert not status.hold, "one bad sample is not yet a stale link"
    status, _ = monitor.update(4.1, invalid, last_perception_s=4.0, started_s=0.0)
    assert status.hold and not status.geotag
    status, changes = monitor.update(4.2, GOOD, last_perception_s=4.1, started_s=0.0)
    assert not status.hold and [(c.condition, c.active) for c in changes] == [(TELEMETRY_STALE, False)]


def test_battery_below_reserve_requests_return_and_stays_latched():
    monitor = FailsafeMonitor(battery_reserve_pct=30.0)
    status, changes = monitor.update(1.0, dataclasses.replace(GOOD, battery_pct=29.0), 0.9, 0.0)
    assert status.return_home and [c.condition for c in changes] == [BATTERY_LOW]
    assert not status.hold, "returning home is not holding"
    status, changes = monitor.update(2.0, dataclasses.replace(GOOD, battery_pct=31.0), 1.9, 0.0)
    assert status.return_home and changes == []
