"""Height above the ground, not above home (the governor's part).

The harness judges height from the true ground under the vehicle; the
governor is given the same ground as its terrain model (``Terrain``:
``ground_amsl_m(lat, lon)``, as a DEM provides it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from autonomy.standoff import SafetyGovernor, StandoffConfig
from autonomy.types import Setpoint, SetpointKind, VehicleState
from tests.autonomy.governor_harness import HOME, HillsTerrain, World, fly, governor_for, square_fence


@dataclass(frozen=True)
class Plateau:
    height_m: float

    def height(self, north, east) -> np.ndarray:
        return np.full(np.shape(north), self.height_m)


@dataclass(frozen=True)
class Ridge:
    """Flat, then rising ``rise_m`` over ``run_m`` from ``foot_m`` north, then flat again."""

    foot_m: float
    run_m: float
    rise_m: float

    def height(self, north, east) -> np.ndarray:
        return self.rise_m * np.clip((np.asarray(north, dtype=float) - self.foot_m) / self.run_m, 0.0, 1.0)


@dataclass(frozen=True)
class Knoll:
    """Flat, but ``height_m`` higher over ``width_m`` north from ``start_m`` north (a rock outcrop)."""

    start_m: float
    width_m: float
    height_m: float

    def height(self, north, east) -> np.ndarray:
        north = np.asarray(north, dtype=float)
        return np.where((north >= self.start_m) & (north <= self.start_m + self.width_m), self.height_m, 0.0)


def empty_world(ground, north: float, above_home_m: float) -> World:
    return World(
        vehicle_pos=np.array([north, 0.0, -above_home_m]),
        vehicle_vel=np.zeros(3),
        animal_pos=np.zeros((0, 2)),
        animal_vel=np.zeros((0, 2)),
        behaviour=np.zeros(0, dtype=int),
        speed=np.zeros(0),
        fence_ne=square_fence(3000.0),
        hills=ground,
    )


def test_over_ground_40_m_above_home_the_minimum_height_holds_above_that_ground():
    # The mission asks for 65 m above home, which is 25 m above this ground.
    world = empty_world(Plateau(40.0), 0.0, above_home_m=105.0)

    def propose(_w: World, t: float) -> Setpoint:
        return Setpoint(t, SetpointKind.POSITION_NED, 0.0, 0.0, -65.0, 0.0)

    flight = fly(world, governor_for(world), propose, duration_s=60.0)
    print(f"plateau 40 m above home, mission at 65 m above home: lowest {flight.lowest_agl_m:.1f} m AGL")
    assert flight.violations == []
    assert flight.lowest_agl_m >= StandoffConfig().min_agl_m


def test_flying_at_a_ridge_the_vehicle_climbs_before_the_ground_rises():
    # 40 m of rise over 150 m (slope 0.27) in the way of a mission holding 70 m above home at full speed.
    cfg = StandoffConfig()
    ridge = Ridge(foot_m=300.0, run_m=150.0, rise_m=40.0)
    world = empty_world(ridge, 0.0, above_home_m=70.0)

    def propose(_w: World, t: float) -> Setpoint:
        return Setpoint(t, SetpointKind.VELOCITY_NED, cfg.cruise_speed_mps, 0.0, 0.0, 0.0)

    flight = fly(world, governor_for(world), propose, duration_s=80.0)
    path = np.array(flight.path)
    at_foot = -path[np.argmax(path[:, 0] >= ridge.foot_m), 2]
    print(f"ridge: {at_foot - 70.0:.1f} m higher at its foot, lowest {flight.lowest_agl_m:.1f} m AGL")
    assert flight.violations == []
    assert path[-1, 0] > ridge.foot_m + ridge.run_m
    # The look-ahead along the velocity saw the ridge coming.
    assert at_foot - 70.0 >= 0.5 * cfg.terrain_lookahead_s * ridge.rise_m / ridge.run_m * cfg.cruise_speed_mps


@pytest.mark.parametrize("lookahead_s", [StandoffConfig().terrain_lookahead_s, 60.0])
def test_a_knoll_5_5_m_across_is_seen_wherever_it_lies_along_the_look_ahead(lookahead_s):
    # Flying north at cruise speed 70 m above flat ground: a 30 m outcrop anywhere within the
    # look-ahead's reach leaves 40 m of height over it, below the 60 m minimum: the governor must climb. Its start is
    # stepped along the whole reach, so that every placement between two ground samples is tried.
    cfg = StandoffConfig(terrain_lookahead_s=lookahead_s)
    reach_m = cfg.cruise_speed_mps * cfg.terrain_lookahead_s
    state = VehicleState(
        0.0, HOME.lat_deg, HOME.lon_deg, HOME.alt_amsl_m + 70.0, 70.0, (cfg.cruise_speed_mps, 0.0, 0.0), 0, 0, 0
    )
    level = Setpoint(0.0, SetpointKind.VELOCITY_NED, cfg.cruise_speed_mps, 0.0, 0.0, 0.0)
    missed = []
    for start in np.arange(0.0, reach_m - 5.5, 0.5):
        terrain = HillsTerrain(Knoll(float(start), 5.5, 30.0))
        verdict = SafetyGovernor(HOME, cfg, terrain=terrain).filter(level, state, [])
        if not (verdict.setpoint.down < 0.0 and verdict.reasons[0].startswith(f"below {cfg.min_agl_m:.0f} m AGL")):
            missed.append(float(start))
    assert missed == []
    # Just beyond the look-ahead's reach it is no reason to climb yet.
    beyond = SafetyGovernor(HOME, cfg, terrain=HillsTerrain(Knoll(reach_m + 0.5, 5.5, 30.0)))
    assert beyond.filter(level, state, []).action == "pass"
