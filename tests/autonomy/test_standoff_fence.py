"""Geofence recovery from any distance outside (the governor's part).

The fence is the mission profile's default, +-1000 m around home; the mission
only wants to hover where the vehicle is, outside it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from autonomy.plane_geometry import Polygon
from autonomy.standoff import StandoffConfig
from tests.autonomy.governor_harness import DT, Behaviour, World, fly, governor_for, hold_here, square_fence

FENCE = square_fence(1000.0)


def outside(north: float, east: float, animals: np.ndarray | None = None) -> World:
    animals = np.zeros((0, 2)) if animals is None else animals
    n = len(animals)
    return World(
        vehicle_pos=np.array([north, east, -80.0]),
        vehicle_vel=np.zeros(3),
        animal_pos=animals,
        animal_vel=np.zeros((n, 2)),
        behaviour=np.full(n, Behaviour.STILL),
        speed=np.zeros(n),
        fence_ne=FENCE,
    )


def reentry(world: World, duration_s: float) -> tuple[float, bool]:
    """Seconds until the vehicle is back inside, and whether it stayed inside from then on."""
    flight = fly(world, governor_for(world), hold_here(world), duration_s)
    inside = Polygon(FENCE).contains(np.array(flight.path)[:, :2])
    assert inside.any(), "never re-entered the geofence"
    cfg = StandoffConfig()
    assert cfg.min_agl_m <= flight.lowest_agl_m and flight.highest_agl_m <= cfg.max_agl_m
    k = int(np.argmax(inside))
    return (k + 1) * DT, bool(inside[k:].all())


@pytest.mark.parametrize(
    "north, east",
    [
        (1010.0, 0.0),
        (1400.0, 0.0),
        (2000.0, 0.0),
        (1000.0 + 10 / math.sqrt(2), 1000.0 + 10 / math.sqrt(2)),
        (1000.0 + 1000 / math.sqrt(2), 1000.0 + 1000 / math.sqrt(2)),
    ],
)
def test_from_any_distance_outside_the_vehicle_heads_straight_back_in(north, east):
    cfg = StandoffConfig()
    distance = float(-Polygon(FENCE).signed_gap(np.array([[north, east]]))[0])
    # Full speed towards the nearest point inside, after accelerating at the command rate.
    bound = distance / cfg.cruise_speed_mps + cfg.cruise_speed_mps / cfg.command_accel_mps2 + 1.0
    seconds, stayed = reentry(outside(north, east), duration_s=bound + 20.0)
    print(f"{distance:.0f} m outside: back inside after {seconds:.1f} s")
    assert seconds <= bound
    assert stayed


def test_recovery_keeps_the_standoff_from_a_herd_inside_the_fence():
    # The nearest way in passes a herd that stands 150 m inside: the vehicle enters elsewhere.
    herd = np.array([[850.0, 0.0], [860.0, 12.0], [845.0, -10.0]])
    world = outside(1050.0, 0.0, herd)
    flight = fly(world, governor_for(world), hold_here(world), duration_s=240.0)
    inside = Polygon(FENCE).contains(np.array(flight.path)[:, :2])
    print(
        f"herd inside the fence: back inside after {(int(np.argmax(inside)) + 1) * DT:.1f} s, "
        f"closest approach {flight.closest_m:.1f} m"
    )
    assert inside.any()
    assert flight.closest_m >= StandoffConfig().min_distance_m
