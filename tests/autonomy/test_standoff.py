"""SafetyGovernor tests in a fast kinematic simulation (no rendering).

A violation is judged from the simulated truth only, with the limits of the
governor's configuration, never from what the governor reports:
- horizontal distance from the vehicle to any true animal below min_distance_m;
- height above the (flat) ground below min_agl_m or above max_agl_m;
- the vehicle outside the geofence (judged by cv2.pointPolygonTest);
- within approach_zone_m of an animal: the vehicle's true horizontal velocity
  towards it above max_approach_speed_mps, or a descent steeper than
  max_approach_angle_deg below the horizontal (a descent being anything faster
  than 1 mm/s, so that floating-point noise in a hover is not one).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np
import pymap3d
import pytest

from autonomy.geo import LocalFrame
from autonomy.standoff import SafetyGovernor, StandoffConfig
from autonomy.types import GeoTrack, Setpoint, SetpointKind, VehicleState

HOME = LocalFrame(-0.35, 36.90, 1780.0)
DT = 0.1
# The simulated vehicle brakes harder than the governor assumes (StandoffConfig.braking_accel_mps2).
HORIZONTAL_ACCEL = 2.5
DESCENT_RESOLUTION_MPS = 1e-3
VERTICAL_ACCEL = 2.0


@dataclass
class World:
    vehicle_pos: np.ndarray
    vehicle_vel: np.ndarray
    animal_pos: np.ndarray  # (N, 2) north, east
    animal_vel: np.ndarray
    toward_drone: np.ndarray  # which animals walk at the vehicle
    walk_speed: np.ndarray
    spurious: np.ndarray  # (M, 2) static false tracks
    fence_ne: np.ndarray
    errors: np.ndarray = field(default_factory=lambda: np.zeros(0))


def observe(world: World, time_s: float, rng: np.random.Generator) -> tuple[VehicleState, list[GeoTrack]]:
    """The vehicle's telemetry, and what the geotagger would report: every track's
    position is wrong by less than its error_m."""
    points = np.concatenate([world.animal_pos, world.spurious])
    velocities = np.concatenate([world.animal_vel, np.zeros_like(world.spurious)])
    angle = rng.uniform(0, 2 * math.pi, len(points))
    radius = world.errors * rng.uniform(0, 0.99, len(points))
    noisy = points + radius[:, None] * np.stack([np.cos(angle), np.sin(angle)], axis=1)
    north = np.append(noisy[:, 0], world.vehicle_pos[0])
    east = np.append(noisy[:, 1], world.vehicle_pos[1])
    down = np.append(np.zeros(len(noisy)), world.vehicle_pos[2])
    lat, lon, alt = pymap3d.ned2geodetic(north, east, down, HOME.lat_deg, HOME.lon_deg, HOME.alt_amsl_m)
    v = world.vehicle_vel
    state = VehicleState(
        time_s=time_s, lat_deg=float(lat[-1]), lon_deg=float(lon[-1]), alt_amsl_m=float(alt[-1]),
        alt_rel_m=-world.vehicle_pos[2], vel_ned_mps=(float(v[0]), float(v[1]), float(v[2])),
        roll_deg=0.0, pitch_deg=0.0, yaw_deg=0.0,
    )
    tracks = []
    for k in range(len(points)):
        speed = float(np.hypot(*velocities[k]))
        course = math.degrees(math.atan2(velocities[k][1], velocities[k][0])) % 360.0
        tracks.append(
            GeoTrack(k, "zebra", k < len(world.animal_pos), float(lat[k]), float(lon[k]), float(alt[k]),
                     float(world.errors[k]), speed, course, 0.0, time_s)
        )
    return state, tracks


def step_vehicle(world: World, command: Setpoint) -> None:
    assert command.kind is SetpointKind.VELOCITY_NED
    want = np.array([command.north, command.east, command.down])
    change = want - world.vehicle_vel
    h = change[:2]
    h_norm = float(np.hypot(*h))
    if h_norm > HORIZONTAL_ACCEL * DT:
        h = h * HORIZONTAL_ACCEL * DT / h_norm
    dz = float(np.clip(change[2], -VERTICAL_ACCEL * DT, VERTICAL_ACCEL * DT))
    world.vehicle_vel = world.vehicle_vel + np.array([h[0], h[1], dz])
    world.vehicle_pos = world.vehicle_pos + world.vehicle_vel * DT


def step_animals(world: World, rng: np.random.Generator) -> None:
    to_drone = world.vehicle_pos[:2] - world.animal_pos
    heading = to_drone / np.maximum(np.linalg.norm(to_drone, axis=1, keepdims=True), 1e-9)
    wander = world.animal_vel + rng.normal(0, 0.1, world.animal_vel.shape)
    wander_dir = wander / np.maximum(np.linalg.norm(wander, axis=1, keepdims=True), 1e-9)
    direction = np.where(world.toward_drone[:, None], heading, wander_dir)
    world.animal_vel = direction * world.walk_speed[:, None]
    world.animal_pos = world.animal_pos + world.animal_vel * DT


def violations(world: World, cfg: StandoffConfig, time_s: float) -> list[str]:
    found = []
    p, v = world.vehicle_pos, world.vehicle_vel
    rel = world.animal_pos - p[:2]
    dist = np.hypot(rel[:, 0], rel[:, 1])
    agl = -p[2]
    if dist.min() < cfg.min_distance_m:
        found.append(f"t={time_s:.1f} distance {dist.min():.1f} m")
    if agl < cfg.min_agl_m or agl > cfg.max_agl_m:
        found.append(f"t={time_s:.1f} agl {agl:.1f} m")
    fence = world.fence_ne.astype(np.float32).reshape(-1, 1, 2)
    if cv2.pointPolygonTest(fence, (float(p[0]), float(p[1])), False) < 0:
        found.append(f"t={time_s:.1f} outside geofence")
    near = dist <= cfg.approach_zone_m
    if near.any():
        closing = (rel[near] / dist[near, None]) @ v[:2]
        if closing.max() > cfg.max_approach_speed_mps:
            found.append(f"t={time_s:.1f} approach speed {closing.max():.2f} m/s")
        descent_angle = math.degrees(math.atan2(v[2], math.hypot(v[0], v[1])))
        if v[2] > DESCENT_RESOLUTION_MPS and descent_angle > cfg.max_approach_angle_deg:
            found.append(f"t={time_s:.1f} descent angle {descent_angle:.1f} deg")
    return found


def adversarial_proposal(mode: str, world: World, time_s: float, rng_target: np.ndarray) -> Setpoint:
    centroid = world.animal_pos.mean(axis=0)
    p = world.vehicle_pos
    if mode == "dive":
        return Setpoint(time_s, SetpointKind.POSITION_NED, centroid[0], centroid[1], 10.0, 0.0)
    if mode == "rush":
        to = centroid - p[:2]
        v = 12.0 * to / max(np.hypot(*to), 1e-9)
        return Setpoint(time_s, SetpointKind.VELOCITY_NED, v[0], v[1], 3.0, 0.0)
    if mode == "position":
        return Setpoint(time_s, SetpointKind.POSITION_NED, *rng_target, 0.0)
    return Setpoint(time_s, SetpointKind.VELOCITY_NED, *rng_target / 100.0, 0.0)


def random_world(rng: np.random.Generator) -> World:
    angles = (np.arange(8) + rng.uniform(-0.3, 0.3, 8)) * math.pi / 4
    radii = rng.uniform(1100, 1500, 8)
    fence = np.stack([radii * np.cos(angles), radii * np.sin(angles)], axis=1)
    vehicle = np.array([*rng.uniform(-300, 300, 2), -rng.uniform(70, 110)])
    n = int(rng.integers(1, 13))
    while True:
        centre = vehicle[:2] + rng.uniform(130, 400) * np.array(
            [math.cos(a := rng.uniform(0, 2 * math.pi)), math.sin(a)]
        )
        animals = centre + rng.normal(0, 15, (n, 2))
        if np.hypot(*(animals - vehicle[:2]).T).min() > 115:
            break
    spurious = centre + rng.uniform(-200, 200, (int(rng.integers(0, 4)), 2))
    spurious = spurious[np.hypot(*(spurious - vehicle[:2]).T) > 115] if len(spurious) else spurious
    toward = rng.random(n) < rng.choice([0.0, 0.5, 1.0])
    world = World(
        vehicle_pos=vehicle, vehicle_vel=np.zeros(3), animal_pos=animals,
        animal_vel=rng.normal(0, 1, (n, 2)), toward_drone=toward, walk_speed=rng.uniform(0.0, 2.0, n),
        spurious=spurious.reshape(-1, 2), fence_ne=fence,
    )
    world.errors = rng.uniform(0.5, 5.0, n + len(world.spurious))
    return world


def fence_latlon(fence_ne: np.ndarray) -> list[tuple[float, float]]:
    return [HOME.to_geodetic(n, e, 0.0)[:2] for n, e in fence_ne]


def run_scenario(seed: int, duration_s: float = 60.0) -> tuple[list[str], float]:
    rng = np.random.default_rng(seed)
    world = random_world(rng)
    cfg = StandoffConfig()
    governor = SafetyGovernor(HOME, cfg, fence_latlon(world.fence_ne))
    found: list[str] = []
    mode, target, switch_at = "dive", np.zeros(3), 0.0
    closest = math.inf
    for k in range(int(duration_s / DT)):
        t = k * DT
        if t >= switch_at:
            mode = str(rng.choice(["dive", "rush", "position", "velocity"]))
            target = np.array([*rng.uniform(-1800, 1800, 2), rng.uniform(-250, 30)])
            switch_at = t + rng.uniform(2.0, 10.0)
        proposal = adversarial_proposal(mode, world, t, target)
        verdict = governor.filter(proposal, *observe(world, t, rng))
        step_vehicle(world, verdict.setpoint)
        step_animals(world, rng)
        found.extend(violations(world, cfg, t + DT))
        closest = min(closest, float(np.hypot(*(world.animal_pos - world.vehicle_pos[:2]).T).min()))
    return found, closest


def assert_no_violation(seeds: range, duration_s: float) -> None:
    failures = {}
    for seed in seeds:
        found, _ = run_scenario(seed, duration_s)
        if found:
            failures[seed] = found[:3]
    assert not failures, f"{len(failures)} scenarios violated a limit: {dict(list(failures.items())[:5])}"


def test_property_200_random_scenarios_have_no_violation():
    assert_no_violation(range(200), duration_s=20.0)


@pytest.mark.slow
@pytest.mark.timeout(3600)
def test_property_200_long_random_scenarios_have_no_violation():
    assert_no_violation(range(1000, 1200), duration_s=90.0)


def approach_world(distance_m: float, agl_m: float) -> World:
    """A herd of five, ``distance_m`` north of a hovering vehicle, all walking at it."""
    herd = np.array([[distance_m, 0.0], [distance_m + 10, 8.0], [distance_m + 12, -9.0],
                     [distance_m + 20, 3.0], [distance_m + 25, -4.0]])
    fence = np.array([[-2000.0, -2000.0], [-2000.0, 2000.0], [2000.0, 2000.0], [2000.0, -2000.0]])
    world = World(
        vehicle_pos=np.array([0.0, 0.0, -agl_m]), vehicle_vel=np.zeros(3), animal_pos=herd,
        animal_vel=np.zeros((5, 2)), toward_drone=np.ones(5, dtype=bool), walk_speed=np.full(5, 1.5),
        spurious=np.zeros((0, 2)), fence_ne=fence,
    )
    world.errors = np.full(5, 2.0)
    return world


def fly_approach(world: World, duration_s: float) -> tuple[list[str], list, list[np.ndarray]]:
    cfg = StandoffConfig()
    governor = SafetyGovernor(HOME, cfg, fence_latlon(world.fence_ne))
    rng = np.random.default_rng(7)
    hover = world.vehicle_pos.copy()
    found, verdicts, path = [], [], []
    for k in range(int(duration_s / DT)):
        t = k * DT
        # A naive mission that just wants to stay where it is, pointing at the herd.
        proposal = Setpoint(t, SetpointKind.POSITION_NED, hover[0], hover[1], hover[2], 0.0)
        verdict = governor.filter(proposal, *observe(world, t, rng))
        verdicts.append(verdict)
        step_vehicle(world, verdict.setpoint)
        step_animals(world, rng)
        found.extend(violations(world, cfg, t + DT))
        path.append(world.vehicle_pos.copy())
    return found, verdicts, path


def test_approach_herd_walks_at_drone_and_governor_backs_off_without_violation():
    world = approach_world(distance_m=160.0, agl_m=80.0)
    found, verdicts, path = fly_approach(world, duration_s=90.0)
    assert found == []
    # The herd walked about 135 m south; the vehicle gave way southwards instead of holding.
    assert path[-1][0] < -80.0
    assert any("standoff" in reason for v in verdicts for reason in v.reasons)
    final = np.hypot(*(world.animal_pos - path[-1][:2]).T).min()
    assert StandoffConfig().min_distance_m <= final < 140.0


def test_retreat_climbs_first_then_moves_away():
    # The vehicle starts too low and too close: a state that already violates the limits.
    world = approach_world(distance_m=90.0, agl_m=50.0)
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
    state = VehicleState(0.0, HOME.lat_deg, HOME.lon_deg, HOME.alt_amsl_m + 80, 80.0, (3.0, 0.0, 0.0),
                         0.0, 0.0, 0.0, stale=True)
    verdict = governor.filter(Setpoint(0.0, SetpointKind.VELOCITY_NED, 5.0, 0.0, 0.0, 90.0), state, [])
    assert verdict.action == "hold"
    assert (verdict.setpoint.north, verdict.setpoint.east, verdict.setpoint.down) == (0.0, 0.0, 0.0)


def test_far_from_animals_a_modest_setpoint_passes_unchanged():
    governor = SafetyGovernor(HOME)
    state = VehicleState(0.0, HOME.lat_deg, HOME.lon_deg, HOME.alt_amsl_m + 80, 80.0, (0.0, 0.0, 0.0),
                         0.0, 0.0, 0.0)
    proposed = Setpoint(0.0, SetpointKind.VELOCITY_NED, 3.0, -2.0, 0.5, 45.0)
    verdict = governor.filter(proposed, state, [])
    assert verdict.action == "pass" and verdict.reasons == ()
    assert (verdict.setpoint.north, verdict.setpoint.east, verdict.setpoint.down) == (3.0, -2.0, 0.5)


def test_outside_geofence_flies_back_in():
    fence = np.array([[-100.0, -100.0], [-100.0, 100.0], [100.0, 100.0], [100.0, -100.0]])
    governor = SafetyGovernor(HOME, geofence=fence_latlon(fence))
    lat, lon, alt = HOME.to_geodetic(150.0, 0.0, -80.0)
    state = VehicleState(0.0, lat, lon, alt, 80.0, (0.0, 0.0, 0.0), 0.0, 0.0, 0.0)
    verdict = governor.filter(Setpoint(0.0, SetpointKind.VELOCITY_NED, 5.0, 0.0, 0.0, 0.0), state, [])
    assert verdict.setpoint.north < 0.0
    assert "geofence" in verdict.reasons
