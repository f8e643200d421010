from __future__ import annotations

import math

import pytest

from autonomy.geo import LocalFrame
from autonomy.gimbal import GimbalConfig, GimbalController, GimbalMode, herd_target
from autonomy.types import GeoTrack, VehicleState

HOME = LocalFrame(-0.35, 36.90, 1780.0)


def at(north: float, east: float, track_id: int = 1, confident: bool = True) -> GeoTrack:
    lat, lon, alt = HOME.to_geodetic(north, east, 0.0)
    return GeoTrack(track_id, "zebra", confident, lat, lon, alt, 2.0, 0.0, 0.0, 0.0, 1.0)


def hovering(height: float = 100.0, time_s: float = 0.0) -> VehicleState:
    return VehicleState(
        time_s, HOME.lat_deg, HOME.lon_deg, HOME.alt_amsl_m + height, height, (0.0, 0.0, 0.0), 0.0, 0.0, 0.0
    )


@pytest.mark.parametrize(
    "north, east, pitch, yaw",
    [(100.0, 0.0, -45.0, 0.0), (0.0, 100.0, -45.0, 90.0), (-173.2, 0.0, -30.0, 180.0), (0.0, -57.74, -60.0, 270.0)],
)
def test_points_at_the_target(north, east, pitch, yaw):
    command = GimbalController().command(hovering(100.0), [at(north, east)])
    assert command.pitch_deg == pytest.approx(pitch, abs=0.05)
    assert abs((command.yaw_deg - yaw + 180.0) % 360.0 - 180.0) < 0.05
    assert command.mode is GimbalMode.STREAM


def test_centroid_of_confident_tracks_ignores_spurious_ones():
    tracks = [at(100.0, -20.0, 1), at(100.0, 20.0, 2), at(-300.0, 0.0, 3, confident=False)]
    lat, lon, _ = herd_target(tracks)
    n, e, _ = HOME.to_ned(lat, lon, HOME.alt_amsl_m)
    assert (n, e) == pytest.approx((100.0, 0.0), abs=0.01)


def test_selected_track_wins_over_the_centroid():
    tracks = [at(100.0, 0.0, 1), at(0.0, 100.0, 2)]
    command = GimbalController().command(hovering(100.0), tracks, selected_id=2)
    assert command.yaw_deg == pytest.approx(90.0, abs=0.05)
    assert command.target_track_id == 2


def test_nothing_to_look_at_gives_no_command():
    assert GimbalController().command(hovering(), [at(100.0, 0.0, confident=False)]) is None


def test_pitch_is_limited():
    controller = GimbalController(GimbalConfig(max_pitch_deg=-20.0))
    command = controller.command(hovering(10.0), [at(1000.0, 0.0)])  # 0.6 degrees below the horizon
    assert command.pitch_deg == -20.0


def test_deadband_holds_small_changes_and_follows_large_ones():
    controller = GimbalController(GimbalConfig(deadband_deg=2.0))
    first = controller.command(hovering(100.0, 0.0), [at(100.0, 0.0)])
    # 1 m east at 100 m range: about 0.6 degrees of yaw, inside the deadband.
    small = controller.command(hovering(100.0, 0.1), [at(100.0, 1.0)])
    assert (small.pitch_deg, small.yaw_deg) == (first.pitch_deg, first.yaw_deg)
    large = controller.command(hovering(100.0, 0.2), [at(100.0, 10.0)])
    assert large.yaw_deg == pytest.approx(math.degrees(math.atan2(10.0, 100.0)), abs=0.05)


def test_roi_mode_carries_the_herd_location():
    controller = GimbalController(GimbalConfig(mode=GimbalMode.ROI))
    target = at(50.0, 50.0)
    command = controller.command(hovering(), [target])
    assert command.mode is GimbalMode.ROI
    assert (command.target_lat_deg, command.target_lon_deg) == pytest.approx((target.lat_deg, target.lon_deg))


def test_stream_rate_must_be_at_least_5_hz():
    with pytest.raises(ValueError):
        GimbalConfig(stream_rate_hz=2.0)
