"""One SafetyGovernor step at a time against figures worked out by hand from its documented limits.

Flat ground at home, no fence: the vehicle and each zebra are placed by north/east offsets from home. With
the default StandoffConfig: min distance 100 m, margin 5 m, braking 1 m/s2, approach 2 m/s less 0.3 m/s
within 300 m, cruise 8 m/s, climb 3 m/s, descent 2 m/s, command changes 2 m/s2, heights 60-120 m (5 m
margin), position gain 0.5 /s, retreat 3 m/s after climbing to 70 m.
"""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pymap3d
import pytest

from autonomy.geo import LocalFrame
from autonomy.standoff import SafetyGovernor, StandoffConfig
from autonomy.types import GeoTrack, Setpoint, SetpointKind, VehicleState
from tests.autonomy.governor_harness import HOME, fence_latlon, geodetic_to_ne, ned_to_geodetic, square_fence


def state(north=0.0, east=0.0, agl=80.0, velocity=(0.0, 0.0, 0.0), time_s=10.0) -> VehicleState:
    lat, lon, alt = ned_to_geodetic(np.array([[north, east, -agl]]))
    return VehicleState(
        time_s=time_s,
        lat_deg=float(lat[0]),
        lon_deg=float(lon[0]),
        alt_amsl_m=float(alt[0]),
        alt_rel_m=agl,
        vel_ned_mps=velocity,
        roll_deg=0.0,
        pitch_deg=0.0,
        yaw_deg=0.0,
    )


def zebra(north, east, track_id=1, speed=0.0, course=0.0, error=0.0, seen_s=10.0) -> GeoTrack:
    lat, lon, alt = ned_to_geodetic(np.array([[north, east, 0.0]]))
    return GeoTrack(
        track_id, "zebra", True, float(lat[0]), float(lon[0]), float(alt[0]), error, speed, course, 0.0, seen_s
    )


def velocity(north=0.0, east=0.0, down=0.0, time_s=10.0) -> Setpoint:
    return Setpoint(time_s, SetpointKind.VELOCITY_NED, north, east, down, 0.0)


def governed(verdict) -> tuple[float, float, float]:
    return verdict.setpoint.north, verdict.setpoint.east, verdict.setpoint.down


def first_step(proposal: Setpoint, vehicle: VehicleState, tracks=(), config: StandoffConfig | None = None):
    """The verdict on a first call: no control period yet, so no slew limit."""
    return SafetyGovernor(HOME, config or StandoffConfig()).filter(proposal, vehicle, list(tracks))


def test_far_from_any_animal_only_the_speed_limit_binds():
    verdict = first_step(velocity(north=12.0), state(), [zebra(-2000.0, 0.0)])
    assert governed(verdict) == pytest.approx((8.0, 0.0, 0.0), abs=1e-6)
    # The mission's 12 m/s was cut: a log that said "pass" would hide it.
    assert (verdict.action, verdict.reasons) == ("limit", ("speed limit",))


def test_a_proposal_at_the_cruise_speed_itself_passes_unchanged():
    verdict = first_step(velocity(north=8.0), state(), [zebra(-2000.0, 0.0)])
    assert governed(verdict) == pytest.approx((8.0, 0.0, 0.0), abs=1e-9)
    assert (verdict.action, verdict.reasons) == ("pass", ())


def test_only_the_limit_that_binds_is_named_not_one_with_half_a_metre_a_second_to_spare():
    # Zebra 1, 150 m north, holds the northward speed to its zone's 1.7 m/s. Zebra 2, 310 m east, allows
    # sqrt(1.7^2 + 2 * 1 * 10) = 4.8 m/s towards it, and the 4.3 m/s east asked (with 6 north, within the
    # cruise speed) stays 0.5 m/s below that.
    zebras = [zebra(150.0, 0.0, track_id=1), zebra(0.0, 310.0, track_id=2)]
    verdict = first_step(velocity(north=6.0, east=4.3), state(), zebras)
    assert governed(verdict) == pytest.approx((1.7, 4.3, 0.0), abs=1e-6)
    assert (verdict.action, verdict.reasons) == ("limit", ("standoff track 1",))


@pytest.mark.parametrize(
    "trot, expected",
    [
        # 110 m from a zebra trotting in at 5 m/s, the braking curve leaves sqrt(2 * 1 * 5) - 5 = -1.84 m/s: the
        # vehicle must back off at 1.84 m/s, and the 7.9 m/s east asked then meets the 8 m/s speed limit.
        (5.0, ((-(5.0 - math.sqrt(10.0)), math.sqrt(64.0 - (5.0 - math.sqrt(10.0)) ** 2), 0.0),
               ("speed limit", "standoff track 1"))),
        # Trotting at 4 m/s: 0.84 m/s back, and 7.9 m/s east still fits inside the speed limit.
        (4.0, ((-(4.0 - math.sqrt(10.0)), 7.9, 0.0), ("standoff track 1",))),
    ],
)  # fmt: skip
def test_a_limit_that_pushes_the_command_onto_the_speed_limit_names_both(trot, expected):
    velocity_ned, reasons = expected
    verdict = first_step(velocity(east=7.9), state(), [zebra(110.0, 0.0, speed=trot, course=180.0)])
    assert governed(verdict) == pytest.approx(velocity_ned, abs=1e-6)
    assert (verdict.action, verdict.reasons) == ("limit", reasons)


def test_too_fast_a_proposal_is_limited_as_the_same_heading_at_cruise_speed():
    # A zebra 150 m north binds the northward speed; asking 16 m/s north-east or 8 m/s the same way is one thing.
    zebras = [zebra(150.0, 0.0)]
    fast = first_step(velocity(north=16.0 / math.sqrt(2), east=16.0 / math.sqrt(2)), state(), zebras)
    cruise = first_step(velocity(north=8.0 / math.sqrt(2), east=8.0 / math.sqrt(2)), state(), zebras)
    assert governed(fast) == pytest.approx(governed(cruise), abs=1e-9)
    assert "standoff track 1" in fast.reasons and "speed limit" in fast.reasons


@pytest.mark.parametrize(
    "distance, walking_in, allowed",
    [
        # Beyond the 300 m zone the closing speed brakes to 1.7 m/s by its edge: sqrt(1.7^2 + 2 * 1 * 10).
        (310.0, 0.0, math.sqrt(1.7**2 + 20.0)),
        # A zebra walking in at 1 m/s takes its speed off: sqrt((1.7 + 1)^2 + 20) - 1.
        (310.0, 1.0, math.sqrt(2.7**2 + 20.0) - 1.0),
        # Inside the zone the approach limit itself, 2 m/s less the 0.3 m/s margin.
        (200.0, 0.0, 1.7),
        # 1 m beyond the 105 m the standoff braking curve allows sqrt(2 * 1 * 1) = 1.41 m/s.
        (106.0, 0.0, math.sqrt(2.0)),
    ],
)
def test_the_closing_speed_towards_a_zebra_is_its_braking_curve(distance, walking_in, allowed):
    # The zebra is due north and walks south at the vehicle; the mission asks for 8 m/s north.
    track = zebra(distance, 0.0, speed=walking_in, course=180.0)
    verdict = first_step(velocity(north=8.0), state(), [track])
    north, east, down = governed(verdict)
    assert north == pytest.approx(allowed, abs=1e-6) and east == pytest.approx(0.0, abs=1e-6) and down == 0.0
    assert "standoff track 1" in verdict.reasons


def test_the_position_error_counts_against_the_distance():
    # 111 m away with a 5 m error is 106 m: sqrt(2) m/s, as the exact 106 m above.
    verdict = first_step(velocity(north=8.0), state(), [zebra(111.0, 0.0, error=5.0)])
    assert verdict.setpoint.north == pytest.approx(math.sqrt(2.0), abs=1e-6)


def test_an_unseen_zebra_keep_out_grows_at_its_top_speed():
    # Seen 0.2 s ago: 17.9 m/s x 0.2 s = 3.58 m nearer; 109.58 m reads as 106 m.
    verdict = first_step(velocity(north=8.0), state(time_s=10.2), [zebra(109.58, 0.0, seen_s=10.0)])
    assert verdict.setpoint.north == pytest.approx(math.sqrt(2.0), abs=1e-4)


def test_a_position_setpoint_becomes_the_gain_times_the_error():
    target = Setpoint(10.0, SetpointKind.POSITION_NED, 4.0, -2.0, -81.0, 0.0)
    verdict = first_step(target, state(agl=80.0), [zebra(-2000.0, 0.0)])
    assert governed(verdict) == pytest.approx((2.0, -1.0, -0.5), abs=1e-3)
    assert verdict.action == "pass"


@pytest.mark.parametrize(
    "agl, asked_down, expected_down, reason",
    [
        # Below the 65 m floor: climb at the gain times the shortfall plus 0.2, 0.5 * 4 + 0.2 = 2.2 m/s.
        (61.0, 2.0, -2.2, "min 60 m AGL"),
        # Above it a descent brakes to the floor: sqrt(2 * 1 * 1) at 66 m.
        (66.0, 2.0, math.sqrt(2.0), "min 60 m AGL"),
        # At the floor itself a descent stops there; nothing to climb back.
        (65.0, 2.0, 0.0, "min 60 m AGL"),
        (80.0, 2.0, 2.0, None),
        # At the ceiling itself a climb stops there; nothing to descend back.
        (115.0, -3.0, 0.0, "max 120 m AGL"),
        # Near the 115 m ceiling a climb brakes to it: sqrt(2 * 1 * 1) at 114 m.
        (114.0, -3.0, -math.sqrt(2.0), "max 120 m AGL"),
        (114.5, -3.0, -1.0, "max 120 m AGL"),
        # Far from it only the 3 m/s climb rate binds.
        (90.0, -4.0, -3.0, "max climb 3 m/s"),
        # Above the ceiling: down at the gain times the excess plus 0.2, 0.5 * 2 + 0.2 = 1.2 m/s.
        (117.0, 0.0, 1.2, "max 120 m AGL"),
    ],
)
def test_height_limits_brake_the_vertical_speed(agl, asked_down, expected_down, reason):
    verdict = first_step(velocity(down=asked_down), state(agl=agl), [zebra(-2000.0, 0.0)])
    assert verdict.setpoint.down == pytest.approx(expected_down, abs=1e-6)
    if reason is None:
        assert verdict.reasons == ()
    else:
        assert reason in verdict.reasons


def test_the_braking_curves_follow_the_configured_deceleration():
    # At 2 m/s2 the braking speed over 1 m is sqrt(2 * 2 * 1) = 2 m/s, towards the ceiling and towards a zebra.
    # With the approach zone at the standoff itself, the zone's own limit (sqrt(1.7^2 + 2 * 2 * 6)) is looser.
    config = StandoffConfig(braking_accel_mps2=2.0, command_accel_mps2=2.5, approach_zone_m=100.0)
    verdict = first_step(velocity(down=-3.0), state(agl=114.0), [zebra(-2000.0, 0.0)], config)
    assert verdict.setpoint.down == pytest.approx(-2.0, abs=1e-6)
    verdict = first_step(velocity(north=8.0), state(), [zebra(106.0, 0.0)], config)
    assert verdict.setpoint.north == pytest.approx(2.0, abs=1e-6)


def test_an_intruder_is_named_with_its_distance_and_the_vehicle_backs_straight_away():
    verdict = first_step(velocity(north=2.0), state(agl=80.0), [zebra(90.0, 0.0, track_id=7, error=2.0)])
    assert verdict.action == "retreat"
    assert "track 7 within 100 m (88.0 m)" in verdict.reasons and "retreat: moving away" in verdict.reasons
    assert governed(verdict) == pytest.approx((-3.0, 0.0, 0.0), abs=1e-6)


def test_a_retreat_climbs_first_below_the_retreat_height():
    verdict = first_step(velocity(), state(agl=65.0), [zebra(90.0, 0.0)])
    assert "retreat: climbing first" in verdict.reasons
    assert governed(verdict) == pytest.approx((0.0, 0.0, -3.0), abs=1e-6)


@pytest.mark.parametrize("agl, climbing", [(66.0, True), (68.0, False)])
def test_the_retreat_height_stays_below_the_ceiling_margin(agl, climbing):
    # With a 72 m ceiling the retreat climbs to 67 m (ceiling less margin), not to 60 + 10 m.
    config = StandoffConfig(min_agl_m=60.0, max_agl_m=72.0, retreat_climb_m=10.0)
    verdict = first_step(velocity(), state(agl=agl), [zebra(90.0, 0.0)], config)
    assert ("retreat: climbing first" in verdict.reasons) is climbing
    assert ("retreat: moving away" in verdict.reasons) is not climbing


def test_a_command_changes_by_at_most_the_command_acceleration_per_step():
    governor = SafetyGovernor(HOME, StandoffConfig())
    far = [zebra(-2000.0, 0.0)]
    governor.filter(velocity(time_s=10.0), state(time_s=10.0), far)
    verdict = governor.filter(velocity(north=8.0, time_s=10.1), state(time_s=10.1), far)
    # 2 m/s2 over 0.1 s.
    assert governed(verdict) == pytest.approx((0.2, 0.0, 0.0), abs=1e-6)


def test_flying_fast_at_a_zebra_the_command_slews_down_towards_the_safe_speed():
    # At 8 m/s north, 200 m from a zebra: the approach limit, 1.7 m/s, is out of one step's reach, so the
    # command turns towards it at 2 m/s2: 7.8 m/s after 0.1 s.
    governor = SafetyGovernor(HOME, StandoffConfig())
    moving = (8.0, 0.0, 0.0)
    governor.filter(velocity(north=8.0, time_s=10.0), state(north=-50.0, velocity=moving, time_s=10.0), [])
    verdict = governor.filter(
        velocity(north=8.0, time_s=10.1), state(velocity=moving, time_s=10.1), [zebra(200.0, 0.0, seen_s=10.1)]
    )
    north, east, _ = governed(verdict)
    assert north == pytest.approx(7.8, abs=1e-6) and east == pytest.approx(0.0, abs=1e-6)
    assert verdict.action == "limit" and verdict.reasons == ("standoff track 1",)


def fenced(half_side_m: float = 100.0) -> SafetyGovernor:
    """A governor whose geofence is the square of ``half_side_m`` around home."""
    return SafetyGovernor(HOME, StandoffConfig(), fence_latlon(square_fence(half_side_m)))


@pytest.mark.parametrize(
    "east, allowed",
    [
        # 10 m inside the east edge: an eastward speed that brakes by the 5 m margin, sqrt(2 * 1 * 5).
        (90.0, math.sqrt(10.0)),
        # 5.5 m inside: sqrt(2 * 1 * 0.5) = 1 m/s.
        (94.5, 1.0),
    ],
)
def test_towards_a_fence_edge_the_speed_brakes_by_its_margin(east, allowed):
    verdict = fenced().filter(velocity(east=8.0), state(east=east), [])
    north, governed_east, _ = governed(verdict)
    assert governed_east == pytest.approx(allowed, abs=1e-6) and north == pytest.approx(0.0, abs=1e-6)
    assert "geofence" in verdict.reasons


@pytest.mark.parametrize(
    "east, inward",
    [
        # Within the 5 m margin a hover is pushed back in at the gain times the intrusion: 0.5 * (5 - 3).
        (97.0, 1.0),
        # 0.5 m inside the edge: 0.5 * 4.5.
        (99.5, 2.25),
    ],
)
def test_within_the_fence_margin_the_vehicle_is_pushed_back_in(east, inward):
    verdict = fenced().filter(velocity(), state(east=east), [])
    assert verdict.setpoint.east == pytest.approx(-inward, abs=1e-6)
    assert "geofence" in verdict.reasons


def test_outside_the_fence_a_retreat_still_heads_back_in_at_the_retreat_speed():
    # 10 m outside the east edge, with a zebra 90 m north: the retreat backs off south, and the fence's
    # one demand from outside, at least the 3 m/s retreat speed inwards (west), holds as well.
    verdict = fenced().filter(velocity(), state(north=0.0, east=110.0), [zebra(90.0, 110.0)])
    north, east, _ = governed(verdict)
    assert east <= -3.0 + 1e-6 and north <= 1e-6
    assert "geofence" in verdict.reasons


class Plateau:
    """Ground 50 m above home from ``edge_m`` on along one axis (north or east of home), the home plane before."""

    def __init__(self, axis: str, edge_m: float) -> None:
        self.axis, self.edge_m = axis, edge_m

    def ground_amsl_m(self, lat_deg: float, lon_deg: float) -> float:
        north, east = geodetic_to_ne(lat_deg, lon_deg)
        return HOME.alt_amsl_m + (50.0 if (north if self.axis == "north" else east) >= self.edge_m else 0.0)


@pytest.mark.parametrize("axis", ["north", "east"])
@pytest.mark.parametrize("edge_m, seen", [(78.0, True), (82.0, False)])
def test_the_ground_ahead_counts_as_far_as_the_terrain_look_ahead(axis, edge_m, seen):
    # At 8 m/s the 10 s look-ahead reaches 80 m: a plateau 50 m high from 78 m on leaves 50 m of the 100 m
    # height, below the 60 m floor; from 82 m on it is out of reach.
    moving = (8.0, 0.0, 0.0) if axis == "north" else (0.0, 8.0, 0.0)
    governor = SafetyGovernor(HOME, StandoffConfig(), terrain=Plateau(axis, edge_m))
    verdict = governor.filter(velocity(*moving[:2]), state(agl=100.0, velocity=moving), [])
    assert ("below 60 m AGL (50.0 m)" in verdict.reasons) is seen
    assert verdict.setpoint.down <= 0.0, "no descent over the ground the vehicle is above"


NORTHERN = LocalFrame(60.0, 10.0, 200.0)


class NorthernPlateau:
    """Ground 50 m up from ``edge_m`` north or east of NORTHERN, placed by pymap3d's exact geodesy."""

    def __init__(self, axis: str, edge_m: float) -> None:
        self.axis, self.edge_m = axis, edge_m

    def ground_amsl_m(self, lat_deg: float, lon_deg: float) -> float:
        home = NORTHERN
        north, east, _ = pymap3d.geodetic2ned(
            lat_deg, lon_deg, home.alt_amsl_m, home.lat_deg, home.lon_deg, home.alt_amsl_m
        )
        return home.alt_amsl_m + (50.0 if (north if self.axis == "north" else east) >= self.edge_m else 0.0)


@pytest.mark.parametrize("axis", ["north", "east"])
@pytest.mark.parametrize("edge_m, seen", [(79.99, True), (80.01, False)])
def test_at_60_degrees_north_the_look_ahead_ends_within_a_centimetre_of_80_m(axis, edge_m, seen):
    # Where a degree of longitude is half as long as at the equator and the meridian's radius of curvature
    # differs from the equator's by 1 %, the 10 s look-ahead at 8 m/s still ends 80 m ahead to a centimetre (the
    # local radii of curvature are exact to far less over 80 m; ellipsoid terms wrong by a tenth move it 3-8 cm).
    moving = (8.0, 0.0, 0.0) if axis == "north" else (0.0, 8.0, 0.0)
    vehicle = VehicleState(10.0, NORTHERN.lat_deg, NORTHERN.lon_deg, NORTHERN.alt_amsl_m + 100.0, 100.0, moving,
                           0.0, 0.0, 0.0)  # fmt: skip
    governor = SafetyGovernor(NORTHERN, StandoffConfig(), terrain=NorthernPlateau(axis, edge_m))
    verdict = governor.filter(velocity(*moving[:2]), vehicle, [])
    assert ("below 60 m AGL (50.0 m)" in verdict.reasons) is seen


def test_a_verdict_carries_the_proposal_it_judged():
    proposal = velocity(north=2.0)
    assert first_step(proposal, state()).proposed == proposal
    held = first_step(proposal, dataclasses.replace(state(), position_valid=False))
    assert (held.action, held.reasons, held.proposed) == ("hold", ("vehicle position invalid or stale",), proposal)


def test_outside_the_fence_with_no_animal_the_vehicle_retreats_inside_and_says_so():
    verdict = fenced().filter(velocity(north=4.0), state(north=0.0, east=110.0), [])
    assert verdict.action == "retreat"
    assert "outside: heading for the nearest point inside" in verdict.reasons
    north, east, _ = governed(verdict)
    assert east == pytest.approx(-8.0, abs=1e-6) and north == pytest.approx(0.0, abs=1e-6)


def test_an_intruder_at_the_height_floor_itself_is_not_reported_below_it():
    verdict = first_step(velocity(), state(agl=60.0), [zebra(90.0, 0.0)])
    assert verdict.action == "retreat"
    assert not any(reason.startswith("below 60 m AGL") for reason in verdict.reasons), verdict.reasons


def test_a_climb_command_slews_like_any_other():
    governor = SafetyGovernor(HOME, StandoffConfig())
    governor.filter(velocity(time_s=10.0), state(time_s=10.0), [])
    verdict = governor.filter(velocity(down=-3.0, time_s=10.1), state(time_s=10.1), [])
    # From hover, 2 m/s2 over 0.1 s: 0.2 m/s up, not the 3 m/s asked.
    assert governed(verdict) == pytest.approx((0.0, 0.0, -0.2), abs=1e-6)


@pytest.mark.parametrize("east, limited", [(310.0, True), (320.0, False)])
def test_descending_near_a_zebra_keeps_the_approach_angle_from_one_stop_away(east, limited):
    # Descending at 2 m/s while flying north at 2 m/s: within 300 + 5 m of a zebra, plus the 8 m covered in
    # the 1 s it takes to stop descending (2 m/s at 2 m/s2), the descent is held to tan(45 - 5 deg) x 2 m/s.
    verdict = first_step(velocity(north=2.0, down=2.0), state(), [zebra(0.0, east)])
    allowed = math.tan(math.radians(40.0)) * 2.0
    assert verdict.setpoint.down == pytest.approx(allowed if limited else 2.0, abs=1e-6)
    assert ("approach angle 45 deg" in verdict.reasons) is limited


@pytest.mark.parametrize(
    "speed, course, east, limited",
    [
        # Walking straight at the vehicle at 2 m/s: the stop takes 1 s, in which the gap closes by 8 + 2 m, so the
        # angle holds from 305 + 10 = 315 m.
        (2.0, 270.0, 314.5, True),
        (2.0, 270.0, 315.5, False),
        # Walking away at 2 m/s: it opens no room (the vehicle may still fly at it), so the reach stays 313 m.
        (2.0, 90.0, 312.5, True),
        (2.0, 90.0, 313.5, False),
        # Standing still: 313 m, as for any animal.
        (0.0, 0.0, 313.5, False),
    ],
)
def test_a_zebra_walking_in_brings_the_approach_angle_out_by_its_closing_speed(speed, course, east, limited):
    zebras = [zebra(0.0, east, speed=speed, course=course)]
    verdict = first_step(velocity(north=2.0, down=2.0), state(), zebras)
    allowed = math.tan(math.radians(40.0)) * 2.0
    assert verdict.setpoint.down == pytest.approx(allowed if limited else 2.0, abs=1e-6)
    assert ("approach angle 45 deg" in verdict.reasons) is limited


@pytest.mark.parametrize("east, limited", [(316.5, True), (317.5, False)])
def test_a_faster_descent_takes_longer_to_stop_and_keeps_the_approach_angle_from_farther(east, limited):
    # At 3 m/s of descent the stop takes 1.5 s (at 2 m/s2), in which the vehicle covers 12 m at cruise speed:
    # the angle holds from 305 + 12 = 317 m.
    config = StandoffConfig(max_descent_mps=3.0)
    verdict = first_step(velocity(north=2.0, down=2.0), state(), [zebra(0.0, east)], config)
    allowed = math.tan(math.radians(40.0)) * 2.0
    assert verdict.setpoint.down == pytest.approx(allowed if limited else 2.0, abs=1e-6)


def test_an_intruder_walking_in_while_the_vehicle_climbs_first_is_outpaced():
    # 90 m from a zebra walking in at 2 m/s, 65 m up: the retreat climbs to 70 m before it moves away, but
    # hovering meanwhile would let the zebra close in, so the vehicle backs off at least at its speed.
    verdict = first_step(velocity(), state(agl=65.0), [zebra(90.0, 0.0, speed=2.0, course=180.0)])
    assert verdict.action == "retreat" and "retreat: climbing first" in verdict.reasons
    north, east, down = governed(verdict)
    assert -north >= 2.0 - 1e-6 and down < 0.0


@pytest.mark.parametrize(
    "current, asked, steadiest",
    [
        # Slowing from 2 m/s north: the command slews to 1.8 m/s and the horizontal speed never dips below it.
        ((2.0, 0.0), (1.0, 0.0), 1.8),
        # Reversing through zero (0.1 north to 0.1 south): the speed passes through 0 on the way.
        ((0.1, 0.0), (-1.0, 0.0), 0.0),
        # Speeding up from 1 m/s north to 1.2: the slowest point is where it starts, not before it.
        ((1.0, 0.0), (2.0, 0.0), 1.0),
    ],
)
def test_the_descent_angle_holds_at_the_slowest_point_of_a_turn(current, asked, steadiest):
    governor = SafetyGovernor(HOME, StandoffConfig())
    moving = (*current, 2.0)
    governor.filter(velocity(*current, down=2.0, time_s=10.0), state(velocity=moving, time_s=10.0), [])
    verdict = governor.filter(
        velocity(*asked, down=2.0, time_s=10.1), state(velocity=moving, time_s=10.1), [zebra(0.0, 200.0, seen_s=10.1)]
    )
    assert verdict.setpoint.down == pytest.approx(math.tan(math.radians(40.0)) * steadiest, abs=1e-6)


class Ridge:
    """Ground 50 m above home between 15 and 25 m north of home, the home plane elsewhere."""

    def ground_amsl_m(self, lat_deg: float, lon_deg: float) -> float:
        north, _ = geodetic_to_ne(lat_deg, lon_deg)
        return HOME.alt_amsl_m + (50.0 if 15.0 <= north <= 25.0 else 0.0)


class NoData:
    def ground_amsl_m(self, lat_deg: float, lon_deg: float) -> float:
        return math.nan


def test_the_look_ahead_samples_the_ground_from_here_on_and_says_when_it_has_none():
    moving = (8.0, 0.0, 0.0)
    # At 8 m/s the samples lie 0, 20, 40, 60 and 80 m ahead: a ridge 15-25 m ahead is among them.
    ridge = SafetyGovernor(HOME, StandoffConfig(), terrain=Ridge())
    assert "below 60 m AGL (50.0 m)" in ridge.filter(velocity(8.0), state(agl=100.0, velocity=moving), []).reasons
    blank = SafetyGovernor(HOME, StandoffConfig(), terrain=NoData())
    verdict = blank.filter(velocity(8.0), state(agl=100.0, velocity=moving), [])
    assert "no terrain height here: ground taken as the home plane" in verdict.reasons


@pytest.mark.parametrize("axis", [0, 1], ids=["north", "east"])
@pytest.mark.parametrize("latitude", [-0.35, 60.0])
@pytest.mark.parametrize("edge_m, seen", [(79.5, True), (80.5, False)])
def test_the_look_ahead_reaches_its_distance_to_half_a_metre_at_any_latitude(axis, latitude, edge_m, seen):
    home = LocalFrame(latitude, 10.0, 500.0)

    class Step:
        def ground_amsl_m(self, lat_deg: float, lon_deg: float) -> float:
            offset = pymap3d.geodetic2ned(lat_deg, lon_deg, 500.0, latitude, 10.0, 500.0)[axis]
            return 500.0 + (50.0 if offset >= edge_m else 0.0)

    here = VehicleState(
        time_s=10.0,
        lat_deg=latitude,
        lon_deg=10.0,
        alt_amsl_m=600.0,
        alt_rel_m=100.0,
        vel_ned_mps=(8.0, 0.0, 0.0) if axis == 0 else (0.0, 8.0, 0.0),
        roll_deg=0.0,
        pitch_deg=0.0,
        yaw_deg=0.0,
    )
    proposal = velocity(8.0) if axis == 0 else velocity(0.0, 8.0)
    verdict = SafetyGovernor(home, StandoffConfig(), terrain=Step()).filter(proposal, here, [])
    assert ("below 60 m AGL (50.0 m)" in verdict.reasons) is seen


def test_between_a_fence_edge_and_a_zebra_the_vehicle_escapes_along_the_edge_climbing():
    # 3 m inside the north edge (within its 5 m margin: 1 m/s inwards demanded) with a zebra 101 m due south
    # (inside the 105 m keep-out: away demanded): no velocity meets both. The escape runs along the edge at the
    # 8 m/s cruise speed, keeping the 1 m it has beyond the 100 m limit, and climbs at the 3 m/s maximum.
    verdict = fenced().filter(velocity(), state(north=97.0, east=0.0), [zebra(-4.0, 0.0)])
    assert verdict.action == "retreat"
    assert verdict.reasons[-2:] == (
        "no safe horizontal velocity",
        "escaping at 8.0 m/s and climbing (predicted clearance 1.0 m)",
    )
    north, east, down = governed(verdict)
    assert (north, abs(east), down) == pytest.approx((0.0, 8.0, -3.0), abs=1e-6)


def test_a_position_setpoint_below_moves_down_at_the_gain_times_the_error():
    # 2 m below the vehicle: 0.5 /s x 2 m = 1 m/s down.
    verdict = first_step(Setpoint(10.0, SetpointKind.POSITION_NED, 0.0, 0.0, -78.0, 0.0), state(agl=80.0))
    assert governed(verdict) == pytest.approx((0.0, 0.0, 1.0), abs=1e-3)


def test_a_held_vehicle_is_told_to_stop_with_a_velocity_setpoint():
    held = first_step(velocity(north=2.0, down=1.0), dataclasses.replace(state(), stale=True))
    assert held.setpoint.kind is SetpointKind.VELOCITY_NED
    assert governed(held) == (0.0, 0.0, 0.0)


@pytest.mark.parametrize("vertices", [3, 4])
def test_a_geofence_needs_three_vertices_and_a_real_polygon(vertices):
    corners = square_fence(100.0)
    triangle = corners[:3] if vertices == 3 else corners
    SafetyGovernor(HOME, StandoffConfig(), fence_latlon(triangle))
    with pytest.raises(ValueError) as few:
        SafetyGovernor(HOME, StandoffConfig(), fence_latlon(corners[:2]))
    assert str(few.value) == "geofence needs at least 3 (lat, lon) vertices, got 2"
    with pytest.raises(ValueError) as repeated:
        SafetyGovernor(HOME, StandoffConfig(), fence_latlon(np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 20.0]])))
    assert str(repeated.value) == "geofence: polygon has repeated consecutive vertices"


def test_after_a_long_gap_the_command_still_changes_by_at_most_one_second_of_acceleration():
    governor = SafetyGovernor(HOME, StandoffConfig())
    governor.filter(velocity(time_s=10.0), state(time_s=10.0), [])
    # 1.5 s since the last command: the step counts as 1 s, so 2 m/s of change at 2 m/s2.
    verdict = governor.filter(velocity(north=8.0, down=2.0, time_s=11.5), state(time_s=11.5), [])
    assert governed(verdict) == pytest.approx((2.0, 0.0, 2.0), abs=1e-6)


def test_a_descent_command_slews_like_any_other():
    governor = SafetyGovernor(HOME, StandoffConfig())
    governor.filter(velocity(time_s=10.0), state(time_s=10.0), [])
    verdict = governor.filter(velocity(down=2.0, time_s=10.1), state(time_s=10.1), [])
    assert governed(verdict) == pytest.approx((0.0, 0.0, 0.2), abs=1e-6)


def test_a_ring_of_zebras_just_outside_the_keep_out_leaves_no_lasting_escape_and_the_governor_says_so():
    # Eight zebras 103 m round: inside every 105 m keep-out, so any velocity closes on some of them, yet none
    # is within 100 m. The asked velocity would leave no escape, so the best escape is flown, on the level.
    ring = [
        zebra(103.0 * math.cos(k * math.pi / 4), 103.0 * math.sin(k * math.pi / 4), track_id=k + 1) for k in range(8)
    ]
    verdict = first_step(velocity(north=2.0), state(agl=80.0), ring)
    assert verdict.action == "retreat"
    assert "an escape would close" in verdict.reasons
    (escaping,) = [r for r in verdict.reasons if r.startswith("escaping at ")]
    assert re.fullmatch(r"escaping at \d+\.\d m/s \(predicted clearance -?\d+\.\d m\)", escaping), escaping
    assert verdict.setpoint.down == 0.0


def test_a_retreat_at_exactly_the_retreat_height_moves_away_without_climbing():
    verdict = first_step(velocity(), state(agl=70.0), [zebra(90.0, 0.0)])
    assert "retreat: moving away" in verdict.reasons and "retreat: climbing first" not in verdict.reasons


def test_trapped_on_a_later_step_the_climb_slews_in_like_any_command():
    governor = fenced()
    where, trap = state(north=97.0, east=0.0, time_s=10.0), [zebra(-4.0, 0.0, seen_s=10.0)]
    governor.filter(velocity(time_s=10.0), where, trap)
    later = dataclasses.replace(where, time_s=10.1)
    verdict = governor.filter(velocity(time_s=10.1), later, [zebra(-4.0, 0.0, seen_s=10.1)])
    assert "no safe horizontal velocity" in verdict.reasons
    # From hover, 0.1 s at 2 m/s2 towards the 3 m/s climb.
    assert verdict.setpoint.down == pytest.approx(-0.2, abs=1e-6)


def test_without_a_geofence_the_governor_has_none():
    governor = SafetyGovernor(HOME, StandoffConfig())
    assert governor.fence_ne is None


def test_a_slow_descent_near_a_zebra_keeps_the_approach_angle_too():
    # 1 m/s down while flying 1 m/s north, 200 m from a zebra: held to tan(40 deg) x 1 m/s.
    verdict = first_step(velocity(north=1.0, down=1.0), state(), [zebra(0.0, 200.0)])
    assert verdict.setpoint.down == pytest.approx(math.tan(math.radians(40.0)), abs=1e-6)


def test_an_unknown_vehicle_velocity_is_taken_as_hovering():
    # Telemetry without a velocity (NaN): the governor still limits the command, predicting from a hover.
    unknown = state(velocity=(math.nan, math.nan, math.nan))
    verdict = first_step(velocity(north=8.0), unknown, [zebra(106.0, 0.0)])
    assert governed(verdict) == pytest.approx((math.sqrt(2.0), 0.0, 0.0), abs=1e-6)


class _FlatGround:
    def ground_amsl_m(self, lat_deg: float, lon_deg: float) -> float:
        return HOME.alt_amsl_m


def test_with_a_dem_and_a_zebra_near_an_unknown_velocity_is_judged_as_a_hover():
    # The terrain look-ahead and the escape's prediction both start from the velocity: NaN in either would
    # poison the verdict, so an unknown one is a hover all through.
    cfg = StandoffConfig()
    tracks = [zebra(107.0, 0.0, speed=2.0, course=180.0)]
    verdicts = [
        SafetyGovernor(HOME, cfg, terrain=_FlatGround()).filter(velocity(north=1.5), state(velocity=v), tracks)
        for v in ((math.nan, math.nan, math.nan), (0.0, 0.0, 0.0))
    ]
    assert verdicts[0].reasons == verdicts[1].reasons
    assert governed(verdicts[0]) == pytest.approx(governed(verdicts[1]), abs=1e-12)
    assert all(math.isfinite(x) for x in governed(verdicts[0]))


def test_half_a_metre_inside_the_fence_is_inside_it():
    verdict = fenced().filter(velocity(), state(north=0.0, east=99.5), [])
    assert verdict.action == "limit"
    assert "outside: heading for the nearest point inside" not in verdict.reasons


def test_beyond_the_zone_and_at_a_fence_the_braking_curves_use_the_configured_deceleration():
    config = StandoffConfig(braking_accel_mps2=2.0)
    # 10 m beyond the 300 m zone at 2 m/s2: sqrt(1.7^2 + 2 x 2 x 10) towards the zebra.
    verdict = first_step(velocity(north=8.0), state(), [zebra(310.0, 0.0)], config)
    assert verdict.setpoint.north == pytest.approx(math.sqrt(1.7**2 + 40.0), abs=1e-6)
    # 10 m inside the east edge, 5 m beyond its margin: sqrt(2 x 2 x 5) eastwards.
    fence = SafetyGovernor(HOME, config, fence_latlon(square_fence(100.0)))
    assert fence.filter(velocity(east=8.0), state(east=90.0), []).setpoint.east == pytest.approx(
        math.sqrt(20.0), abs=1e-3
    )


def test_a_change_smaller_than_one_step_is_made_whole_not_overshot():
    governor = SafetyGovernor(HOME, StandoffConfig())
    governor.filter(velocity(time_s=10.0), state(time_s=10.0), [])
    # 0.1 m/s asked, 0.2 m/s of change allowed in the 0.1 s step: the command is 0.1 m/s.
    verdict = governor.filter(velocity(north=0.1, time_s=10.1), state(time_s=10.1), [])
    assert governed(verdict) == pytest.approx((0.1, 0.0, 0.0), abs=1e-9)


@pytest.mark.parametrize(
    "north, east, away",
    [
        (0.5, 0.0, (-3.0, 0.0)),  # half a metre north: straight south
        (0.0, -0.5, (0.0, 3.0)),  # half a metre west: straight east
        (0.0, 0.0, (3.0, 0.0)),  # right underneath: no bearing is away from it, and the retreat takes north
    ],
)
def test_a_zebra_under_or_beside_the_vehicle_is_backed_away_from_along_its_own_bearing(north, east, away):
    verdict = first_step(velocity(), state(agl=80.0), [zebra(north, east)])
    assert verdict.reasons[-1] == "retreat: moving away"
    assert governed(verdict) == pytest.approx((*away, 0.0), abs=1e-6)


@pytest.mark.parametrize("fleeing", [0.5, 2.0, 4.0])
def test_a_fleeing_intruder_is_never_followed_even_when_an_animal_behind_pushes_the_vehicle_at_it(fleeing):
    # Zebra 1 is 95 m north, inside the standoff, running off north; zebra 2 stands at the keep-out's
    # edge 105 m south, walking in at 1 m/s. Keeping zebra 2 off needs 1 m/s northwards, which is
    # following zebra 1: within 100 m, flying at a fleeing animal is the chase the standoff exists to
    # prevent, so no velocity meets both limits, and the governor escapes sideways and climbs instead.
    tracks = [zebra(95.0, 0.0, track_id=1, speed=fleeing, course=0.0), zebra(-105.0, 0.0, track_id=2, speed=1.0)]
    verdict = first_step(velocity(), state(agl=80.0), tracks)
    north, east, down = governed(verdict)
    assert "no safe horizontal velocity" in verdict.reasons
    assert north <= 1e-9 and abs(east) > abs(north) and down < 0.0


def test_right_above_a_zebra_with_another_north_east_the_retreat_still_takes_north():
    # No bearing is away from the zebra underneath, so the retreat asks for 3 m/s north. A second zebra
    # stands 120 m north-east (bearing 60 deg): flying north closes on it at cos 60 = half the speed, so
    # its 1.7 m/s approach limit lets the north heading fly 3.4 m/s, the candidate nearest 3 m/s north.
    # (Asking for more than 3 m/s would pick a heading west of north, which that limit slows less.)
    ne = 120.0 * np.array([math.cos(math.radians(60.0)), math.sin(math.radians(60.0))])
    verdict = first_step(velocity(), state(agl=80.0), [zebra(0.0, 0.0, track_id=1), zebra(*ne, track_id=2)])
    assert verdict.reasons[-1] == "retreat: moving away"
    assert governed(verdict) == pytest.approx((3.0, 0.0, 0.0), abs=1e-6)
