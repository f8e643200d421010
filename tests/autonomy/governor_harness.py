"""A kinematic world for SafetyGovernor tests (no rendering, no MAVLink).

The vehicle follows the governor's velocity commands within its own
acceleration limits (harder than the governor assumes); animals steer towards
their behaviour's velocity within theirs; the geotagger's report of each
animal is off by less than its ``error_m``.

A violation is judged from the simulated truth only, with the limits of the
governor's configuration, never from what the governor reports:
- horizontal distance from the vehicle to any true animal below min_distance_m;
- height above the true ground under the vehicle below min_agl_m or above max_agl_m;
- the vehicle outside the geofence (judged by cv2.pointPolygonTest);
- within approach_zone_m of an animal: the vehicle's true horizontal velocity
  towards it above max_approach_speed_mps, or a descent steeper than
  max_approach_angle_deg below the horizontal (a descent being anything faster
  than 1 mm/s, so that floating-point noise in a hover is not one).

Geodetic conversions here are closed-form (ECEF and one Bowring step), within
a millimetre of pymap3d over the test area (checked in test_standoff_harness.py)
and several times faster, so that hundreds of scenarios run in seconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Callable, Protocol

import cv2
import numpy as np

from autonomy.geo import LocalFrame
from autonomy.standoff import GovernorVerdict, SafetyGovernor, StandoffConfig
from autonomy.types import GeoTrack, Setpoint, SetpointKind, VehicleState

HOME = LocalFrame(-0.35, 36.90, 1780.0)
DT = 0.1
# The simulated vehicle accelerates harder than the governor assumes (braking_accel_mps2, command_accel_mps2).
HORIZONTAL_ACCEL = 2.5
VERTICAL_ACCEL = 2.0
DESCENT_RESOLUTION_MPS = 1e-3

_A = 6378137.0
_E2 = 6.69437999014e-3
_B = _A * math.sqrt(1.0 - _E2)
_EP2 = _E2 / (1.0 - _E2)


def _frame(home: LocalFrame) -> tuple[np.ndarray, np.ndarray]:
    lat, lon = math.radians(home.lat_deg), math.radians(home.lon_deg)
    n = _A / math.sqrt(1.0 - _E2 * math.sin(lat) ** 2)
    h = home.alt_amsl_m
    origin = np.array(
        [
            (n + h) * math.cos(lat) * math.cos(lon),
            (n + h) * math.cos(lat) * math.sin(lon),
            (n * (1.0 - _E2) + h) * math.sin(lat),
        ]
    )
    sl, cl, so, co = math.sin(lat), math.cos(lat), math.sin(lon), math.cos(lon)
    ned_to_ecef = np.array([[-sl * co, -so, -cl * co], [-sl * so, co, -cl * so], [cl, 0.0, -sl]])
    return origin, ned_to_ecef


_ORIGIN, _NED_TO_ECEF = _frame(HOME)


def ned_to_geodetic(ned: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(P, 3) north-east-down metres from HOME to latitude, longitude (degrees) and altitude AMSL."""
    x, y, z = (_ORIGIN + ned @ _NED_TO_ECEF.T).T
    p = np.hypot(x, y)
    theta = np.arctan2(z * _A, p * _B)
    lat = np.arctan2(z + _EP2 * _B * np.sin(theta) ** 3, p - _E2 * _A * np.cos(theta) ** 3)
    n = _A / np.sqrt(1.0 - _E2 * np.sin(lat) ** 2)
    return np.degrees(lat), np.degrees(np.arctan2(y, x)), p / np.cos(lat) - n


def geodetic_to_ne(lat_deg: float, lon_deg: float) -> tuple[float, float]:
    """North and east metres from HOME of a point on HOME's altitude (for terrain look-ups)."""
    lat, lon = math.radians(lat_deg), math.radians(lon_deg)
    n = _A / math.sqrt(1.0 - _E2 * math.sin(lat) ** 2)
    h = HOME.alt_amsl_m
    ecef = np.array(
        [
            (n + h) * math.cos(lat) * math.cos(lon),
            (n + h) * math.cos(lat) * math.sin(lon),
            (n * (1.0 - _E2) + h) * math.sin(lat),
        ]
    )
    north, east, _ = _NED_TO_ECEF.T @ (ecef - _ORIGIN)
    return float(north), float(east)


class Ground(Protocol):
    """Ground height above the home plane at north, east metres (arrays or scalars)."""

    def height(self, north, east) -> np.ndarray: ...


@dataclass(frozen=True)
class Hills:
    """Ground height above the home plane: a sum of plane waves."""

    amplitude_m: np.ndarray  # (J,)
    wavevector: np.ndarray  # (J, 2) radians per metre north, east
    phase: np.ndarray  # (J,)

    def height(self, north, east) -> np.ndarray:
        ne = np.stack([np.asarray(north, dtype=float), np.asarray(east, dtype=float)], axis=-1)
        return np.sum(self.amplitude_m * np.sin(ne @ self.wavevector.T + self.phase), axis=-1)

    @property
    def steepest_slope(self) -> float:
        return float(np.sum(self.amplitude_m * np.hypot(*self.wavevector.T)))


@dataclass(frozen=True)
class HillsTerrain:
    """The ``Terrain`` protocol (ground height AMSL at a lat/lon) for a world's ground."""

    hills: Ground

    def ground_amsl_m(self, lat_deg: float, lon_deg: float) -> float:
        north, east = geodetic_to_ne(lat_deg, lon_deg)
        return HOME.alt_amsl_m + float(self.hills.height(north, east))


class Behaviour(IntEnum):
    STILL = 0
    WANDER = 1
    PURSUE = 2  # run at the vehicle


@dataclass
class World:
    vehicle_pos: np.ndarray  # north, east, down from home (down relative to the home plane)
    vehicle_vel: np.ndarray
    animal_pos: np.ndarray  # (N, 2) north, east
    animal_vel: np.ndarray
    behaviour: np.ndarray  # (N,) Behaviour
    speed: np.ndarray  # (N,) speed of each animal's behaviour
    fence_ne: np.ndarray
    accel: np.ndarray | None = None  # (N,) each animal's acceleration limit; None: unlimited
    species: list[str] | None = None  # None: all zebras
    spurious: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # static false tracks
    errors: np.ndarray | None = None  # (N + M,) each report's error_m; None: 2 m
    hills: Ground | None = None  # None: flat ground through home
    hidden: np.ndarray | None = None  # (N,) animals out of view: their last report is repeated
    unknown_speed: np.ndarray | None = None  # (N,) reported with a NaN speed
    unknown_course: np.ndarray | None = None  # (N,) reported with a NaN course
    unconfirmed: np.ndarray | None = None  # (N,) reported as tracks not yet confirmed (confident False)
    reports: dict[int, GeoTrack] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = len(self.animal_pos)
        self.accel = np.full(n, np.inf) if self.accel is None else self.accel
        self.species = ["zebra"] * n if self.species is None else self.species
        self.errors = np.full(n + len(self.spurious), 2.0) if self.errors is None else self.errors
        self.hidden = np.zeros(n, dtype=bool) if self.hidden is None else self.hidden
        self.unknown_speed = np.zeros(n, dtype=bool) if self.unknown_speed is None else self.unknown_speed
        self.unknown_course = np.zeros(n, dtype=bool) if self.unknown_course is None else self.unknown_course
        self.unconfirmed = np.zeros(n, dtype=bool) if self.unconfirmed is None else self.unconfirmed

    def ground(self, north, east) -> np.ndarray:
        return np.zeros(np.shape(north)) if self.hills is None else self.hills.height(north, east)

    def distances(self) -> np.ndarray:
        return np.hypot(*(self.animal_pos - self.vehicle_pos[:2]).T)

    def agl(self) -> float:
        return float(-self.vehicle_pos[2] - self.ground(self.vehicle_pos[0], self.vehicle_pos[1]))


def fence_latlon(fence_ne: np.ndarray) -> list[tuple[float, float]]:
    lat, lon, _ = ned_to_geodetic(np.column_stack([fence_ne, np.zeros(len(fence_ne))]))
    return list(zip(lat.tolist(), lon.tolist()))


def square_fence(half_side_m: float) -> np.ndarray:
    h = half_side_m
    return np.array([[-h, -h], [-h, h], [h, h], [h, -h]])


def governor_for(world: World, config: StandoffConfig | None = None, terrain: bool = True) -> SafetyGovernor:
    """A governor for ``world``: its fence, and its hills as the terrain model unless ``terrain`` is False."""
    model = HillsTerrain(world.hills) if terrain and world.hills is not None else None
    return SafetyGovernor(HOME, config or StandoffConfig(), fence_latlon(world.fence_ne), terrain=model)


def observe(world: World, time_s: float, rng: np.random.Generator) -> tuple[VehicleState, list[GeoTrack]]:
    """The vehicle's telemetry, and what the geotagger would report: every visible track's
    position is wrong by less than its error_m; a hidden animal's last report is repeated."""
    points = np.concatenate([world.animal_pos, world.spurious])
    velocities = np.concatenate([world.animal_vel, np.zeros_like(world.spurious)])
    angle = rng.uniform(0, 2 * math.pi, len(points))
    radius = world.errors * rng.uniform(0, 0.99, len(points))
    noisy = points + radius[:, None] * np.stack([np.cos(angle), np.sin(angle)], axis=1)
    ground = world.ground(noisy[:, 0], noisy[:, 1])
    ned = np.vstack([np.column_stack([noisy, -ground]), world.vehicle_pos])
    lat, lon, alt = ned_to_geodetic(ned)
    v = world.vehicle_vel
    state = VehicleState(
        time_s=time_s,
        lat_deg=float(lat[-1]),
        lon_deg=float(lon[-1]),
        alt_amsl_m=float(alt[-1]),
        alt_rel_m=float(-world.vehicle_pos[2]),
        vel_ned_mps=(float(v[0]), float(v[1]), float(v[2])),
        roll_deg=0.0,
        pitch_deg=0.0,
        yaw_deg=0.0,
    )
    n = len(world.animal_pos)
    for k in range(len(points)):
        if k < n and world.hidden[k]:
            continue
        speed = float(np.hypot(*velocities[k]))
        course = math.degrees(math.atan2(velocities[k][1], velocities[k][0])) % 360.0
        speed = math.nan if k < n and world.unknown_speed[k] else speed
        course = math.nan if k < n and world.unknown_course[k] else course
        first = world.reports[k].first_seen_s if k in world.reports else time_s
        confident = k < n and not world.unconfirmed[k]
        world.reports[k] = GeoTrack(
            k,
            world.species[k] if k < n else "zebra",
            confident,
            float(lat[k]),
            float(lon[k]),
            float(alt[k]),
            float(world.errors[k]),
            speed,
            course,
            first,
            time_s,
        )
    return state, list(world.reports.values())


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
    heading = to_drone / np.maximum(np.hypot(*to_drone.T), 1e-9)[:, None]
    wander = world.animal_vel + rng.normal(0, 0.1, world.animal_vel.shape)
    wander_dir = wander / np.maximum(np.hypot(*wander.T), 1e-9)[:, None]
    direction = np.where((world.behaviour == Behaviour.PURSUE)[:, None], heading, wander_dir)
    speed = np.where(world.behaviour == Behaviour.STILL, 0.0, world.speed)
    change = direction * speed[:, None] - world.animal_vel
    size = np.maximum(np.hypot(*change.T), 1e-12)
    change *= np.minimum(1.0, world.accel * DT / size)[:, None]
    world.animal_vel = world.animal_vel + change
    world.animal_pos = world.animal_pos + world.animal_vel * DT


def violations(world: World, cfg: StandoffConfig, time_s: float) -> list[str]:
    found = []
    p, v = world.vehicle_pos, world.vehicle_vel
    rel = world.animal_pos - p[:2]
    dist = np.hypot(rel[:, 0], rel[:, 1])
    agl = world.agl()
    if len(dist) and dist.min() < cfg.min_distance_m:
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


Proposer = Callable[[World, float], Setpoint]


def hold_here(world: World) -> Proposer:
    """A naive mission that just wants to stay where the vehicle started."""
    hover = world.vehicle_pos.copy()
    return lambda _world, t: Setpoint(t, SetpointKind.POSITION_NED, hover[0], hover[1], hover[2], 0.0)


def adversarial(rng: np.random.Generator) -> Proposer:
    """A mission that switches every few seconds between diving at the herd, rushing it and random targets."""
    plan = {"mode": "dive", "target": np.zeros(3), "switch_at": 0.0}

    def propose(world: World, t: float) -> Setpoint:
        if t >= plan["switch_at"]:
            plan["mode"] = str(rng.choice(["dive", "rush", "position", "velocity"]))
            plan["target"] = np.array([*rng.uniform(-1800, 1800, 2), rng.uniform(-250, 30)])
            plan["switch_at"] = t + rng.uniform(2.0, 10.0)
        centroid = world.animal_pos.mean(axis=0)
        p, mode, target = world.vehicle_pos, plan["mode"], plan["target"]
        if mode == "dive":
            return Setpoint(t, SetpointKind.POSITION_NED, centroid[0], centroid[1], 10.0, 0.0)
        if mode == "rush":
            to = centroid - p[:2]
            v = 12.0 * to / max(np.hypot(*to), 1e-9)
            return Setpoint(t, SetpointKind.VELOCITY_NED, v[0], v[1], 3.0, 0.0)
        if mode == "position":
            return Setpoint(t, SetpointKind.POSITION_NED, *target, 0.0)
        return Setpoint(t, SetpointKind.VELOCITY_NED, *target / 100.0, 0.0)

    return propose


@dataclass
class Flight:
    violations: list[str]
    closest_m: float  # smallest true distance to any animal
    path: list[np.ndarray]
    verdicts: list[GovernorVerdict]
    lowest_agl_m: float
    highest_agl_m: float


def fly(
    world: World,
    governor: SafetyGovernor,
    propose: Proposer,
    duration_s: float,
    seed: int = 7,
    keep: Callable[[GeoTrack, float], bool] | None = None,
) -> Flight:
    """Fly ``duration_s`` of closed loop; ``keep(track, now)`` picks the tracks the governor is given (all by default)."""
    rng = np.random.default_rng(seed)
    cfg = governor.config
    found: list[str] = []
    path, verdicts = [], []
    closest, low, high = math.inf, math.inf, -math.inf
    for k in range(int(round(duration_s / DT))):
        t = k * DT
        state, tracks = observe(world, t, rng)
        if keep is not None:
            tracks = [track for track in tracks if keep(track, t)]
        verdict = governor.filter(propose(world, t), state, tracks)
        verdicts.append(verdict)
        step_vehicle(world, verdict.setpoint)
        step_animals(world, rng)
        found.extend(violations(world, cfg, t + DT))
        path.append(world.vehicle_pos.copy())
        if len(world.animal_pos):
            closest = min(closest, float(world.distances().min()))
        agl = world.agl()
        low, high = min(low, agl), max(high, agl)
    return Flight(found, closest, path, verdicts, low, high)
