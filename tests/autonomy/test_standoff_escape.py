"""The governor never hovers into a violation.

Each closed-loop case flies the kinematic harness with a mission that only
wants to hover where the vehicle started; the closest approach is the true
horizontal distance to the nearest animal.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from autonomy.app.config import AppSettings
from autonomy.standoff import SafetyGovernor, StandoffConfig
from autonomy.types import GeoTrack, Setpoint, SetpointKind, VehicleState
from tests.autonomy.governor_harness import (
    HOME,
    Behaviour,
    World,
    fly,
    governor_for,
    hold_here,
    ned_to_geodetic,
    square_fence,
)

APP_SPEED_CLAMP_MPS = AppSettings().max_animal_speed_mps  # the fastest animal speed the app passes on


def charging(speed_mps: float, distance_m: float = 150.0) -> World:
    """One animal ``distance_m`` north of a hovering vehicle, already running at it."""
    return World(
        vehicle_pos=np.array([0.0, 0.0, -80.0]),
        vehicle_vel=np.zeros(3),
        animal_pos=np.array([[distance_m, 0.0]]),
        animal_vel=np.array([[-speed_mps, 0.0]]),
        behaviour=np.array([Behaviour.PURSUE]),
        speed=np.array([speed_mps]),
        fence_ne=square_fence(3000.0),
    )


def two_herds(distance_m: float = 130.0, speed_mps: float = 1.0) -> World:
    """Two herds of five, ``distance_m`` north and south of a hovering vehicle, both walking at it."""
    offsets = np.array([[0, 0], [10, 8], [12, -9], [20, 3], [25, -4]], dtype=float)
    herds = np.vstack([offsets + [distance_m, 0.0], -offsets - [distance_m, 0.0]])
    return World(
        vehicle_pos=np.array([0.0, 0.0, -80.0]),
        vehicle_vel=np.zeros(3),
        animal_pos=herds,
        animal_vel=np.zeros((10, 2)),
        behaviour=np.full(10, Behaviour.PURSUE),
        speed=np.full(10, speed_mps),
        fence_ne=square_fence(3000.0),
    )


@pytest.mark.parametrize("speed_mps", [7.9, APP_SPEED_CLAMP_MPS])
def test_an_animal_charging_from_150_m_never_gets_within_the_standoff(speed_mps):
    world = charging(speed_mps)
    flight = fly(world, governor_for(world), hold_here(world), duration_s=90.0)
    print(f"charging at {speed_mps} m/s from 150 m: closest approach {flight.closest_m:.2f} m")
    assert flight.violations == []
    assert flight.closest_m >= StandoffConfig().min_distance_m


def test_between_two_converging_herds_the_vehicle_escapes_sideways():
    world = two_herds()
    flight = fly(world, governor_for(world), hold_here(world), duration_s=150.0)
    print(f"two herds from 130 m at 1 m/s: closest approach {flight.closest_m:.2f} m")
    assert flight.violations == []
    assert flight.closest_m >= StandoffConfig().min_distance_m
    # The way out was sideways: the herds came from north and south.
    assert abs(flight.path[-1][1]) > 100.0


def test_the_governor_commands_its_full_speed_in_every_direction():
    # The speed limit is a disc, not a polygon inscribed in it: an escape can always outrun
    # an animal as fast as the app's clamp, whatever the heading.
    cfg = StandoffConfig()
    assert cfg.cruise_speed_mps >= APP_SPEED_CLAMP_MPS
    for bearing in np.linspace(0.0, 2 * math.pi, 73):
        governor = SafetyGovernor(HOME, cfg)
        state = VehicleState(
            0.0, HOME.lat_deg, HOME.lon_deg, HOME.alt_amsl_m + 80, 80.0, (0.0, 0.0, 0.0), 0.0, 0.0, 0.0
        )
        proposed = Setpoint(0.0, SetpointKind.VELOCITY_NED, 20 * math.cos(bearing), 20 * math.sin(bearing), 0.0, 0.0)
        sp = governor.filter(proposed, state, []).setpoint
        assert math.hypot(sp.north, sp.east) == pytest.approx(cfg.cruise_speed_mps, abs=1e-9)


def _zebra(track_id: int, north: float, east: float, speed: float, course_deg: float) -> GeoTrack:
    lat, lon, alt = ned_to_geodetic(np.array([[north, east, 0.0]]))
    return GeoTrack(
        track_id, "zebra", True, float(lat[0]), float(lon[0]), float(alt[0]), 1.0, speed, course_deg, 0.0, 0.0
    )


def test_with_no_velocity_meeting_every_limit_it_escapes_at_full_speed_and_climbs():
    # Two zebras just outside the standoff, north and south, both trotting in: no velocity keeps
    # away from both at their closing speeds. Hovering would let them pass under the vehicle.
    cfg = StandoffConfig()
    governor = SafetyGovernor(HOME, cfg)
    state = VehicleState(0.0, HOME.lat_deg, HOME.lon_deg, HOME.alt_amsl_m + 80, 80.0, (0.0, 0.0, 0.0), 0.0, 0.0, 0.0)
    tracks = [_zebra(1, 103.0, 0.0, 3.0, 180.0), _zebra(2, -103.0, 0.0, 3.0, 0.0)]
    verdict = governor.filter(Setpoint(0.0, SetpointKind.VELOCITY_NED, 0.0, 0.0, 0.0, 0.0), state, tracks)
    sp = verdict.setpoint
    assert verdict.action == "retreat"
    assert math.hypot(sp.north, sp.east) == pytest.approx(cfg.cruise_speed_mps)
    assert abs(sp.north) < 1e-9 or abs(sp.east / sp.north) > 5  # sideways: away from both herds alike
    assert sp.down < 0.0  # climbing towards the ceiling


def test_an_escape_already_nearly_flown_is_commanded_exactly_never_past_the_speed_limit():
    # The same two zebras. A step later the vehicle flies at 99 % of the escape velocity, within one step's
    # change (2 m/s2 over 0.1 s) of it: the command is the escape itself, not a step past it to 8.08 m/s.
    cfg = StandoffConfig()
    governor = SafetyGovernor(HOME, cfg)
    tracks = [_zebra(1, 103.0, 0.0, 3.0, 180.0), _zebra(2, -103.0, 0.0, 3.0, 0.0)]
    hover = VehicleState(0.0, HOME.lat_deg, HOME.lon_deg, HOME.alt_amsl_m + 80, 80.0, (0.0, 0.0, 0.0), 0.0, 0.0, 0.0)
    first = governor.filter(Setpoint(0.0, SetpointKind.VELOCITY_NED, 0.0, 0.0, 0.0, 0.0), hover, tracks).setpoint
    flying = (0.99 * first.north, 0.99 * first.east, 0.0)
    later = VehicleState(0.1, HOME.lat_deg, HOME.lon_deg, HOME.alt_amsl_m + 80, 80.0, flying, 0.0, 0.0, 0.0)
    verdict = governor.filter(Setpoint(0.1, SetpointKind.VELOCITY_NED, 0.0, 0.0, 0.0, 0.0), later, tracks)
    sp = verdict.setpoint
    assert verdict.action == "retreat"
    assert math.hypot(sp.north, sp.east) <= cfg.cruise_speed_mps + 1e-9
    assert math.hypot(sp.north - flying[0], sp.east - flying[1]) <= cfg.command_accel_mps2 * 0.1 + 1e-9


def test_inside_one_keep_out_the_escape_does_not_trade_it_for_another():
    # The vehicle is 30 m inside the keep-out of an animal standing 70 m west, and a herd walks in
    # from 160 m east. Flying straight out of the first would fly at the herd.
    from autonomy.escape import EscapePlanner, Threats

    cfg = StandoffConfig()
    planner = EscapePlanner(cfg.min_distance_m, cfg.cruise_speed_mps, cfg.braking_accel_mps2, cfg.margin_m, None)
    west, east = np.array([0.0, -70.0]), np.array([0.0, 160.0])
    threats = Threats(
        centre=np.array([west, east]),
        reach_m=np.array([0.0, 2.0]),
        speed_mps=np.array([0.0, 1.5]),
        toward_limit_mps=np.full(2, 1.7),
    )
    velocity = planner.best(np.zeros(2), np.zeros(2), threats, math.inf, np.zeros(2)).velocity
    # Fly it: accelerate from a hover at braking_accel_mps2, then on straight for five minutes.
    t = np.arange(0.0, 300.0, 0.1)
    ramp = np.hypot(*velocity) / cfg.braking_accel_mps2
    travelled = np.where(t < ramp, t * t / (2 * ramp), t - ramp / 2)
    path = travelled[:, None] * velocity
    assert np.all(np.hypot(*(path - west).T) >= 70.0 - 1e-6)  # no deeper into the first keep-out
    herd_gap = np.hypot(*(path - east).T) - 2.0 - 1.5 * t
    assert herd_gap.min() >= cfg.min_distance_m  # and never into the herd's, wherever it walks
