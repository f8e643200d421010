"""Property test of the SafetyGovernor: seeded random scenarios in the kinematic harness.

Six families, by seed: a herd as before (slow walkers, false tracks); fast
animals up to the app's speed clamp (8 m/s) charging the vehicle; several herds
converging from different sides; a vehicle starting inside the standoff; a
vehicle in a geofence corner; and hilly terrain (given to the governor as its
terrain model). The mission is adversarial throughout: it dives at the herd,
rushes it or flies to random places.

Escape is kinematically possible when every animal is slower than the
vehicle's speed limit and accelerates less hard than it (``HORIZONTAL_ACCEL``),
and the vehicle starts outside every standoff. The speed limit is
``cruise_speed_mps`` away from a herd on one side; where the way out passes
animals on several sides or runs along the fence, it comes within the approach
zone of some of them, where the limit towards them is the approach speed
(``max_approach_speed_mps`` less ``speed_margin_mps``). There the test demands
no violation at all. Elsewhere (an animal as fast as those limits, or a vehicle
that starts inside a standoff) it reports the smallest distance reached, and
demands that a vehicle starting inside never ends up nearer than it started,
give or take the distance an animal closes while the vehicle gets going.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from autonomy.app.config import AppSettings
from autonomy.plane_geometry import Polygon
from autonomy.standoff import StandoffConfig
from tests.autonomy.governor_harness import (
    DT,
    HORIZONTAL_ACCEL,
    Behaviour,
    Flight,
    Hills,
    World,
    adversarial,
    fly,
    governor_for,
    square_fence,
)

FAMILIES = ("herd", "fast", "herds", "inside", "corner", "terrain")
APP_SPEED_CLAMP_MPS = AppSettings().max_animal_speed_mps  # the fastest animal speed the app passes on


@dataclass
class Scenario:
    seed: int
    family: str
    world: World
    possible: bool


@dataclass
class Outcome:
    scenario: Scenario
    flight: Flight
    start_distance_m: float


def _octagon(rng: np.random.Generator) -> np.ndarray:
    angles = (np.arange(8) + rng.uniform(-0.3, 0.3, 8)) * math.pi / 4
    radii = rng.uniform(1100, 1500, 8)
    return np.stack([radii * np.cos(angles), radii * np.sin(angles)], axis=1)


def _around(
    rng: np.random.Generator,
    centre: np.ndarray,
    distance: tuple[float, float],
    count: int,
    spread_m: float = 15.0,
    bearing: float | None = None,
) -> np.ndarray:
    bearing = rng.uniform(0, 2 * math.pi) if bearing is None else bearing
    middle = centre + rng.uniform(*distance) * np.array([math.cos(bearing), math.sin(bearing)])
    return middle + rng.normal(0, spread_m, (count, 2))


def _animals_clear_of(vehicle: np.ndarray, animals: np.ndarray, clear_m: float) -> np.ndarray:
    return animals[np.hypot(*(animals - vehicle[:2]).T) > clear_m]


def _hills(rng: np.random.Generator, steepest: float) -> Hills:
    count = 3
    wavelength = rng.uniform(500, 2000, count)
    direction = rng.uniform(0, 2 * math.pi, count)
    wavevector = (2 * math.pi / wavelength)[:, None] * np.stack([np.cos(direction), np.sin(direction)], axis=1)
    amplitude = rng.uniform(5, 30, count)
    amplitude *= min(1.0, steepest / float(np.sum(amplitude * 2 * math.pi / wavelength)))
    return Hills(amplitude, wavevector, rng.uniform(0, 2 * math.pi, count))


def _fastest_walk(rng: np.random.Generator) -> float:
    """Mostly below the approach speed limit (escape possible), sometimes above it (reported only)."""
    cfg = StandoffConfig()
    return cfg.max_approach_speed_mps - cfg.speed_margin_mps - 0.05 if rng.random() < 0.8 else 3.0


def _draw(rng: np.random.Generator, family: str):
    fence = _octagon(rng)
    vehicle = np.array([*rng.uniform(-300, 300, 2), -rng.uniform(70, 110)])
    spurious = np.zeros((0, 2))
    hills = None
    clear_m = 115.0
    if family == "herd":
        animals = _around(rng, vehicle[:2], (130, 400), int(rng.integers(1, 13)))
        spurious = _around(rng, vehicle[:2], (150, 400), int(rng.integers(0, 4)), spread_m=120.0)
        behaviour = np.where(rng.random(len(animals)) < rng.choice([0.0, 0.5, 1.0]), Behaviour.PURSUE, Behaviour.WANDER)
        speed = rng.uniform(0.0, 2.0, len(animals))
    elif family == "fast":
        animals = _around(rng, vehicle[:2], (130, 300), int(rng.integers(1, 4)), spread_m=10.0)
        behaviour = np.full(len(animals), Behaviour.PURSUE)
        top = APP_SPEED_CLAMP_MPS if rng.random() < 0.25 else rng.uniform(2.0, APP_SPEED_CLAMP_MPS - 0.1)
        speed = np.minimum(rng.uniform(0.5, 1.0, len(animals)) * top, top)
        speed[0] = top
    elif family == "herds":
        bearings = rng.uniform(0, 2 * math.pi) + np.cumsum(rng.uniform(0.6, 2.5, int(rng.integers(2, 5))))
        sizes = rng.integers(3, 7, len(bearings))
        animals = np.concatenate(
            [_around(rng, vehicle[:2], (150, 400), int(size), bearing=b) for b, size in zip(bearings, sizes)]
        )
        behaviour = np.full(len(animals), Behaviour.PURSUE)
        speed = np.repeat(rng.uniform(0.5, _fastest_walk(rng), len(bearings)), sizes)
    elif family == "inside":
        animals = _around(rng, vehicle[:2], (40, 95), int(rng.integers(1, 6)), spread_m=5.0)
        behaviour = np.where(rng.random(len(animals)) < 0.5, Behaviour.PURSUE, Behaviour.WANDER)
        speed = rng.uniform(0.0, 2.0, len(animals))
        clear_m = 0.0
    elif family == "corner":
        fence = square_fence(1200.0)
        corner = fence[int(rng.integers(4))]
        inwards = -corner / np.hypot(*corner)
        vehicle[:2] = corner + rng.uniform(80, 250) * inwards + rng.normal(0, 30, 2)
        toward = math.atan2(inwards[1], inwards[0]) + rng.uniform(-0.8, 0.8)
        animals = _around(rng, vehicle[:2], (130, 300), int(rng.integers(1, 8)), bearing=toward)
        behaviour = np.full(len(animals), Behaviour.PURSUE)
        speed = rng.uniform(0.5, _fastest_walk(rng), len(animals))
    else:
        hills = _hills(rng, steepest=0.15)
        vehicle[2] = -(float(hills.height(vehicle[0], vehicle[1])) + rng.uniform(70, 110))
        animals = _around(rng, vehicle[:2], (130, 400), int(rng.integers(1, 10)))
        behaviour = np.where(rng.random(len(animals)) < 0.5, Behaviour.PURSUE, Behaviour.WANDER)
        speed = rng.uniform(0.0, 2.0, len(animals))
    return fence, vehicle, animals, behaviour, speed, spurious, hills, clear_m


def scenario(seed: int) -> Scenario:
    rng = np.random.default_rng(seed)
    family = FAMILIES[seed % len(FAMILIES)]
    while True:  # draw again until no animal starts closer than the family allows, and the vehicle is inside
        fence, vehicle, animals, behaviour, speed, spurious, hills, clear_m = _draw(rng, family)
        inside = Polygon(fence).signed_gap(vehicle[None, :2])[0] > StandoffConfig().margin_m
        if inside and np.hypot(*(animals - vehicle[:2]).T).min() > clear_m:
            break
    if len(spurious):
        spurious = _animals_clear_of(vehicle, spurious, 115.0)
    n = len(animals)
    accel = rng.uniform(1.0, HORIZONTAL_ACCEL - 0.1, n)
    walking = rng.normal(0, 1, (n, 2))
    walking *= np.minimum(1.0, np.minimum(speed, 2.0) / np.maximum(np.hypot(*walking.T), 1e-9))[:, None]
    world = World(
        vehicle_pos=vehicle,
        vehicle_vel=np.zeros(3),
        animal_pos=animals,
        animal_vel=walking,
        behaviour=behaviour,
        speed=speed,
        fence_ne=fence,
        accel=accel,
        spurious=spurious,
        errors=rng.uniform(0.5, 5.0, n + len(spurious)),
        hills=hills,
        # Half the animals not yet confirmed, drawn apart so that every other draw stays as it was.
        unconfirmed=np.random.default_rng(seed + 20_000).random(n) < 0.5,
    )
    cfg = StandoffConfig()
    limit = cfg.max_approach_speed_mps - cfg.speed_margin_mps if family in ("herds", "corner") else cfg.cruise_speed_mps
    possible = bool(
        np.all(speed < limit)
        and np.all(accel < HORIZONTAL_ACCEL)
        and world.distances().min() > cfg.min_distance_m + cfg.margin_m + world.errors.max()
    )
    return Scenario(seed, family, world, possible)


def run(seed: int, duration_s: float) -> Outcome:
    s = scenario(seed)
    start = float(s.world.distances().min())
    flight = fly(
        s.world, governor_for(s.world), adversarial(np.random.default_rng(seed + 10_000)), duration_s, seed=seed
    )
    return Outcome(s, flight, start)


def _walked_in_m(world: World) -> float:
    """Starting inside a standoff, the vehicle turns away at once: an animal walking in closes at most what
    it walks in the first control step and while the vehicle gets up to its speed at the governor's command
    rate."""
    speed = float(world.speed.max())
    return speed * DT + speed**2 / (2 * StandoffConfig().command_accel_mps2)


def check(seeds: range, duration_s: float) -> str:
    outcomes = [run(seed, duration_s) for seed in seeds]
    possible = [o for o in outcomes if o.scenario.possible]
    inside = [o for o in outcomes if o.scenario.family == "inside"]
    fast = [o for o in outcomes if not o.scenario.possible and o.scenario.family != "inside"]
    failures = {o.scenario.seed: (o.scenario.family, o.flight.violations[:3]) for o in possible if o.flight.violations}
    nearer = {
        o.scenario.seed: (round(o.start_distance_m, 1), round(o.flight.closest_m, 1))
        for o in inside
        if o.flight.closest_m < o.start_distance_m - _walked_in_m(o.scenario.world)
    }
    summary = (
        f"{len(possible)} scenarios with escape possible: {len(failures)} with a violation; "
        f"{len(fast)} with animals as fast as the limits: smallest distance reached "
        f"{min((o.flight.closest_m for o in fast), default=math.nan):.1f} m; "
        f"{len(inside)} starting inside a standoff: at most "
        f"{max((o.start_distance_m - o.flight.closest_m for o in inside), default=math.nan):.2f} m nearer than at the start"
    )
    print(summary)
    assert not failures, f"{summary}: {dict(list(failures.items())[:5])}"
    assert not nearer, f"{summary}; nearer than they started (start, closest): {dict(list(nearer.items())[:5])}"
    return summary


def test_property_100_scenarios_no_violation_where_escape_is_possible():
    # The default suite's sample (each family about 17 times); the 1200 long ones below are the slow test.
    check(range(100), duration_s=12.0)


@pytest.mark.slow
@pytest.mark.timeout(3600)
def test_property_1200_long_scenarios_no_violation_where_escape_is_possible():
    check(range(1000, 2200), duration_s=60.0)
