"""SafetyGovernor tests in the kinematic harness (tests/autonomy/governor_harness.py)."""

from __future__ import annotations

import numpy as np
import pytest

from autonomy.standoff import SafetyGovernor, StandoffConfig
from autonomy.types import Setpoint, SetpointKind, VehicleState
from tests.autonomy.governor_harness import (
    HOME,
    Behaviour,
    World,
    fence_latlon,
    fly,
    governor_for,
    hold_here,
    square_fence,
)


# The limits hold for every tracked animal, confirmed or not: each scenario runs with both.
HERD_CONFIRMED = pytest.mark.parametrize("confirmed", [True, False], ids=["confirmed", "unconfirmed"])


def approach_world(distance_m: float, agl_m: float, confirmed: bool = True) -> World:
    """A herd of five, ``distance_m`` north of a hovering vehicle, all walking at it."""
    herd = np.array(
        [
            [distance_m, 0.0],
            [distance_m + 10, 8.0],
            [distance_m + 12, -9.0],
            [distance_m + 20, 3.0],
            [distance_m + 25, -4.0],
        ]
    )
    return World(
        vehicle_pos=np.array([0.0, 0.0, -agl_m]),
        vehicle_vel=np.zeros(3),
        animal_pos=herd,
        animal_vel=np.zeros((5, 2)),
        behaviour=np.full(5, Behaviour.PURSUE),
        speed=np.full(5, 1.5),
        fence_ne=square_fence(2000.0),
        unconfirmed=np.full(5, not confirmed),
    )


def fly_approach(world: World, duration_s: float):
    flight = fly(world, governor_for(world), hold_here(world), duration_s)
    return flight.violations, flight.verdicts, flight.path


@HERD_CONFIRMED
def test_approach_herd_walks_at_drone_and_governor_backs_off_without_violation(confirmed):
    world = approach_world(distance_m=160.0, agl_m=80.0, confirmed=confirmed)
    found, verdicts, path = fly_approach(world, duration_s=90.0)
    assert found == []
    # The herd walked about 135 m south; the vehicle gave way southwards instead of holding.
    assert path[-1][0] < -80.0
    assert any("standoff" in reason for v in verdicts for reason in v.reasons)
    final = np.hypot(*(world.animal_pos - path[-1][:2]).T).min()
    assert StandoffConfig().min_distance_m <= final < 140.0


@HERD_CONFIRMED
def test_retreat_climbs_first_then_moves_away(confirmed):
    # The vehicle starts too low and too close: a state that already violates the limits.
    world = approach_world(distance_m=90.0, agl_m=50.0, confirmed=confirmed)
    cfg = StandoffConfig()
    _, verdicts, path = fly_approach(world, duration_s=40.0)
    assert verdicts[0].action == "retreat"
    assert "retreat: climbing first" in verdicts[0].reasons
    climbed = next(k for k, p in enumerate(path) if -p[2] >= cfg.min_agl_m + cfg.retreat_climb_m)
    moving_away = next(k for k, v in enumerate(verdicts) if "retreat: moving away" in v.reasons)
    assert moving_away >= climbed
    # While climbing, the vehicle does not fly towards the herd.
    assert all(p[0] <= path[0][0] + 1e-6 for p in path[:climbed])
    final = np.hypot(*(world.animal_pos - path[-1][:2]).T).min()
    assert final >= cfg.min_distance_m and -path[-1][2] >= cfg.min_agl_m


def test_invalid_telemetry_holds():
    governor = SafetyGovernor(HOME)
    state = VehicleState(
        0.0, HOME.lat_deg, HOME.lon_deg, HOME.alt_amsl_m + 80, 80.0, (3.0, 0.0, 0.0), 0.0, 0.0, 0.0, stale=True
    )
    verdict = governor.filter(Setpoint(0.0, SetpointKind.VELOCITY_NED, 5.0, 0.0, 0.0, 90.0), state, [])
    assert verdict.action == "hold"
    assert (verdict.setpoint.north, verdict.setpoint.east, verdict.setpoint.down) == (0.0, 0.0, 0.0)


def test_far_from_animals_a_modest_setpoint_passes_unchanged():
    governor = SafetyGovernor(HOME)
    state = VehicleState(0.0, HOME.lat_deg, HOME.lon_deg, HOME.alt_amsl_m + 80, 80.0, (0.0, 0.0, 0.0), 0.0, 0.0, 0.0)
    proposed = Setpoint(0.0, SetpointKind.VELOCITY_NED, 3.0, -2.0, 0.5, 45.0)
    verdict = governor.filter(proposed, state, [])
    assert verdict.action == "pass" and verdict.reasons == ()
    assert (verdict.setpoint.north, verdict.setpoint.east, verdict.setpoint.down) == (3.0, -2.0, 0.5)


def test_a_fast_climb_far_below_the_ceiling_is_limited_as_a_climb_rate_not_as_the_ceiling():
    cfg = StandoffConfig()
    governor = SafetyGovernor(HOME)
    for agl_m, reason in (
        (60.0, f"max climb {cfg.max_climb_mps:g} m/s"),
        (cfg.max_agl_m - 1.0, f"max {cfg.max_agl_m:.0f} m AGL"),
    ):
        state = VehicleState(
            0.0, HOME.lat_deg, HOME.lon_deg, HOME.alt_amsl_m + agl_m, agl_m, (0.0, 0.0, 0.0), 0.0, 0.0, 0.0
        )
        verdict = governor.filter(Setpoint(0.0, SetpointKind.VELOCITY_NED, 0.0, 0.0, -8.0, 0.0), state, [])
        assert verdict.action == "limit" and verdict.reasons == (reason,), (agl_m, verdict.reasons)
        assert -verdict.setpoint.down <= cfg.max_climb_mps


def test_outside_geofence_flies_back_in():
    fence = np.array([[-100.0, -100.0], [-100.0, 100.0], [100.0, 100.0], [100.0, -100.0]])
    governor = SafetyGovernor(HOME, geofence=fence_latlon(fence))
    lat, lon, alt = HOME.to_geodetic(150.0, 0.0, -80.0)
    state = VehicleState(0.0, lat, lon, alt, 80.0, (0.0, 0.0, 0.0), 0.0, 0.0, 0.0)
    verdict = governor.filter(Setpoint(0.0, SetpointKind.VELOCITY_NED, 5.0, 0.0, 0.0, 0.0), state, [])
    assert verdict.setpoint.north < 0.0
    assert "geofence" in verdict.reasons
