"""FailsafeMonitor: hold on stalled perception, stale telemetry or blind geotagging, RTL on low battery, recovery."""

from __future__ import annotations

import dataclasses

from autonomy.failsafe import (
    BATTERY_LOW,
    GEOTAG_UNAVAILABLE,
    PERCEPTION_STALLED,
    TELEMETRY_STALE,
    FailsafeConfig,
    FailsafeMonitor,
)
from autonomy.types import VehicleState

GOOD = VehicleState(
    time_s=0.0,
    lat_deg=0.02,
    lon_deg=36.9,
    alt_amsl_m=1860.0,
    alt_rel_m=80.0,
    vel_ned_mps=(0.0, 0.0, 0.0),
    roll_deg=0.0,
    pitch_deg=0.0,
    yaw_deg=0.0,
    battery_pct=80.0,
)


def test_all_well_means_no_hold():
    monitor = FailsafeMonitor(FailsafeConfig(), battery_reserve_pct=25.0)
    status, changes = monitor.update(10.0, GOOD, last_perception_s=9.8, started_s=0.0)
    assert not status.hold and not status.return_home
    assert changes == []


def test_perception_silence_beyond_limit_holds_until_a_result_arrives():
    monitor = FailsafeMonitor(FailsafeConfig(perception_stall_s=1.0))
    status, _ = monitor.update(10.9, GOOD, last_perception_s=10.0, started_s=0.0)
    assert not status.hold
    status, changes = monitor.update(11.1, GOOD, last_perception_s=10.0, started_s=0.0)
    assert status.hold
    assert [(c.condition, c.active) for c in changes] == [(PERCEPTION_STALLED, True)]
    status, changes = monitor.update(11.3, GOOD, last_perception_s=11.25, started_s=0.0)
    assert not status.hold
    assert [(c.condition, c.active) for c in changes] == [(PERCEPTION_STALLED, False)]


def test_perception_that_never_starts_holds_once_the_limit_has_passed_since_start_up():
    monitor = FailsafeMonitor(FailsafeConfig(perception_stall_s=1.0))
    status, changes = monitor.update(5.9, GOOD, last_perception_s=None, started_s=5.0)
    assert not status.hold and changes == []
    status, changes = monitor.update(6.1, GOOD, last_perception_s=None, started_s=5.0)
    assert status.hold and status.active == (PERCEPTION_STALLED,)
    assert [(c.condition, c.active) for c in changes] == [(PERCEPTION_STALLED, True)]
    assert "1.1 s" in changes[0].detail
    status, changes = monitor.update(9.0, GOOD, last_perception_s=8.95, started_s=5.0)
    assert not status.hold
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
    assert status.hold
    status, changes = monitor.update(4.2, GOOD, last_perception_s=4.1, started_s=0.0)
    assert not status.hold and [(c.condition, c.active) for c in changes] == [(TELEMETRY_STALE, False)]


def test_battery_below_reserve_requests_return_and_stays_latched():
    monitor = FailsafeMonitor(battery_reserve_pct=30.0)
    status, changes = monitor.update(1.0, dataclasses.replace(GOOD, battery_pct=29.0), 0.9, 0.0)
    assert status.return_home and [c.condition for c in changes] == [BATTERY_LOW]
    assert not status.hold, "returning home is not holding"
    status, changes = monitor.update(2.0, dataclasses.replace(GOOD, battery_pct=31.0), 1.9, 0.0)
    assert status.return_home and changes == []


def test_blind_geotagging_with_tracks_in_view_holds_until_geotagging_works_again():
    monitor = FailsafeMonitor()
    assert monitor.geotagging(1.0, tracks_in_view=False, unavailable="no fresh gimbal attitude") == []
    status, _ = monitor.update(1.05, GOOD, last_perception_s=1.0, started_s=0.0)
    assert not status.hold, "a blind camera with nothing in view is not yet a hazard"

    changes = monitor.geotagging(1.2, tracks_in_view=True, unavailable="no fresh gimbal attitude")
    assert [(c.condition, c.active) for c in changes] == [(GEOTAG_UNAVAILABLE, True)]
    assert "gimbal" in changes[0].detail and changes[0].statustext == "WL FAILSAFE geotag_unavailable"
    status, changes = monitor.update(1.25, GOOD, last_perception_s=1.2, started_s=0.0)
    assert status.hold and status.active == (GEOTAG_UNAVAILABLE,) and changes == []

    assert monitor.geotagging(1.4, tracks_in_view=False, unavailable="no fresh gimbal attitude") == []
    status, _ = monitor.update(1.45, GOOD, last_perception_s=1.4, started_s=0.0)
    assert status.hold, "animals that just left the view are still near"

    changes = monitor.geotagging(1.6, tracks_in_view=False, unavailable=None)
    assert [(c.condition, c.active) for c in changes] == [(GEOTAG_UNAVAILABLE, False)]
    status, _ = monitor.update(1.65, GOOD, last_perception_s=1.6, started_s=0.0)
    assert not status.hold


def test_every_change_carries_its_time_and_what_happened():
    from autonomy.failsafe import FailsafeChange

    monitor = FailsafeMonitor(FailsafeConfig(perception_stall_s=1.0, telemetry_stale_s=1.0))
    assert monitor.perception_failed(12.0, "boom") == [
        FailsafeChange(12.0, PERCEPTION_STALLED, True, "perception worker failed: boom")
    ]
    # A result stamped at the failure itself is not one after it: still stalled.
    status, changes = monitor.update(12.5, GOOD, last_perception_s=12.0, started_s=0.0)
    assert status.hold and changes == []
    _, changes = monitor.update(12.6, GOOD, last_perception_s=12.55, started_s=0.0)
    assert changes == [FailsafeChange(12.6, PERCEPTION_STALLED, False, "recovered")]
    _, changes = monitor.update(13.0, dataclasses.replace(GOOD, stale=True), last_perception_s=12.95, started_s=0.0)
    assert changes == [FailsafeChange(13.0, TELEMETRY_STALE, True, "vehicle state stale or invalid")]
    assert monitor.geotagging(13.1, True, "no gimbal attitude") == [
        FailsafeChange(13.1, GEOTAG_UNAVAILABLE, True, "tracks in view but geotagging unavailable: no gimbal attitude")
    ]
    _, changes = monitor.update(13.2, dataclasses.replace(GOOD, battery_pct=20.0), last_perception_s=13.15, started_s=0)
    assert FailsafeChange(13.2, BATTERY_LOW, True, "battery 20% < reserve 25%") in changes


def test_a_state_that_is_fresh_but_invalid_is_named_invalid_once_it_has_lasted():
    from autonomy.failsafe import FailsafeChange

    monitor = FailsafeMonitor(FailsafeConfig(telemetry_stale_s=1.0))
    invalid = dataclasses.replace(GOOD, position_valid=False)
    assert monitor.update(20.0, invalid, last_perception_s=19.9, started_s=0.0)[1] == []
    _, changes = monitor.update(21.0, invalid, last_perception_s=20.9, started_s=0.0)
    assert changes == [FailsafeChange(21.0, TELEMETRY_STALE, True, "vehicle state invalid")]


def test_the_limits_are_strict_where_documented():
    # Silent for exactly perception_stall_s is not yet a stall; exactly the reserve is not below it.
    monitor = FailsafeMonitor(FailsafeConfig(perception_stall_s=1.0))
    status, changes = monitor.update(11.0, GOOD, last_perception_s=10.0, started_s=0.0)
    assert not status.hold and changes == []
    status, _ = FailsafeMonitor().update(1.0, dataclasses.replace(GOOD, battery_pct=25.0), 0.9, 0.0)
    assert not status.return_home, "the default reserve is 25 %"
    status, _ = FailsafeMonitor().update(1.0, dataclasses.replace(GOOD, battery_pct=24.9), 0.9, 0.0)
    assert status.return_home


def test_no_vehicle_state_at_all_holds_once_it_has_lasted():
    monitor = FailsafeMonitor(FailsafeConfig(telemetry_stale_s=1.0))
    status, changes = monitor.update(5.0, None, last_perception_s=4.9, started_s=0.0)
    assert not status.hold and changes == []
    status, changes = monitor.update(6.0, None, last_perception_s=5.9, started_s=0.0)
    assert status.hold and [(c.condition, c.detail) for c in changes] == [
        (TELEMETRY_STALE, "vehicle state stale or invalid")
    ]
