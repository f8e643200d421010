"""Non-finite and unknown track values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autonomy.types import GeoTrack, Setpoint, SetpointKind
from tests.autonomy.governor_harness import HOME, Behaviour, World, fly, governor_for, square_fence

GOOD = dict(
    track_id=1,
    species="zebra",
    confident=True,
    lat_deg=HOME.lat_deg,
    lon_deg=HOME.lon_deg,
    alt_amsl_m=HOME.alt_amsl_m,
    error_m=2.0,
    ground_speed_mps=1.0,
    course_deg=90.0,
    first_seen_s=0.0,
    last_seen_s=1.0,
)


@pytest.mark.parametrize("field", ["lat_deg", "lon_deg", "alt_amsl_m", "error_m", "first_seen_s", "last_seen_s"])
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_a_geotrack_refuses_a_position_error_or_time_that_is_not_a_real_number(field, value):
    with pytest.raises(ValueError, match=field.split("_deg")[0] if field.endswith("_deg") else field):
        GeoTrack(**{**GOOD, field: value})


@pytest.mark.parametrize(
    "field, value",
    [("ground_speed_mps", math.inf), ("ground_speed_mps", -1.0), ("course_deg", math.inf), ("course_deg", -math.inf)],
)
def test_a_geotrack_refuses_an_infinite_or_negative_velocity(field, value):
    with pytest.raises(ValueError, match=field):
        GeoTrack(**{**GOOD, field: value})


def test_a_geotrack_takes_nan_speed_and_course_as_unknown():
    track = GeoTrack(**{**GOOD, "ground_speed_mps": math.nan, "course_deg": math.nan})
    assert math.isnan(track.ground_speed_mps) and math.isnan(track.course_deg)


@pytest.mark.parametrize("speed, course", [(True, True), (True, False), (False, True)])
def test_an_animal_of_unknown_velocity_is_avoided_as_if_it_charged_at_its_top_speed(speed, course):
    # A zebra standing 250 m north, on the mission's straight path north; its track's speed,
    # course or both are NaN (unknown).
    world = World(
        vehicle_pos=np.array([0.0, 0.0, -80.0]),
        vehicle_vel=np.zeros(3),
        animal_pos=np.array([[250.0, 0.0]]),
        animal_vel=np.zeros((1, 2)),
        behaviour=np.array([Behaviour.STILL]),
        speed=np.zeros(1),
        fence_ne=square_fence(3000.0),
        unknown_speed=np.array([speed]),
        unknown_course=np.array([course]),
    )

    def propose(_w: World, t: float) -> Setpoint:
        return Setpoint(t, SetpointKind.POSITION_NED, 1000.0, 0.0, -80.0, 0.0)

    flight = fly(world, governor_for(world), propose, duration_s=60.0)
    print(f"unknown speed {speed}, course {course}: closest approach {flight.closest_m:.1f} m")
    assert flight.violations == []
    # A zebra at its top speed could close 250 m before the vehicle got going: it never flew nearer.
    assert flight.closest_m >= 250.0 - 1.0
