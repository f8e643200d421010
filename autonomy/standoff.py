"""The SafetyGovernor: the only path from mission logic to offboard setpoints.

Defaults follow the wildlife-disturbance literature: most species react to
drones below about 60 m above ground and within about 100 m (Bennitt, Bartlam-
Brooks, Hubel & Wilson 2019, "Terrestrial mammalian wildlife responses to
Unmanned Aerial Systems approaches", Scientific Reports 9:2142), and elephant
protocols approach at no more than 2 m/s and at an angle of at most 45 degrees
(Hartmann, Fishlock & Leslie 2021, "First guidelines and suggested best
protocol for surveying African elephants using a drone", Koedoe 63(1)).

Every output is a VELOCITY_NED setpoint, so the speed limits hold for whatever
the governor sends. Position proposals become a proportional velocity towards
the target. Each limit is a constraint on the next horizontal velocity: near a
distance limit the allowed closing speed follows a braking curve
sqrt(2 * a * clearance) for an assumed deceleration ``a`` below the vehicle's
real one, so the vehicle can always stop before the limit. The governor picks
the velocity closest to the proposal that meets every constraint (an exact
2-D projection onto the intersection of half-planes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Sequence

import numpy as np
from pydantic import Field, model_validator

from autonomy.geo import LocalFrame
from autonomy.types import GeoTrack, Setpoint, SetpointKind, VehicleState
from perception.configuration import StrictModel

_SPEED_POLYGON_SIDES = 16
_FEASIBILITY_TOLERANCE = 1e-7


class StandoffConfig(StrictModel):
    min_distance_m: float = Field(
        100.0, ge=0.0, le=2000.0, description="minimum horizontal distance to any animal (Bennitt et al. 2019)"
    )
    min_agl_m: float = Field(
        60.0, ge=0.0, le=500.0, description="minimum height above ground (Bennitt et al. 2019)"
    )
    max_agl_m: float = Field(120.0, gt=0.0, le=500.0, description="maximum height above ground")
    max_approach_speed_mps: float = Field(
        2.0, gt=0.0, le=20.0, description="maximum speed towards any animal (Hartmann et al. 2021)"
    )
    max_approach_angle_deg: float = Field(
        45.0, gt=0.0, le=90.0, description="steepest descent angle near animals (Hartmann et al. 2021)"
    )
    approach_zone_m: float = Field(
        300.0, ge=0.0, le=5000.0, description="horizontal radius around an animal where approach limits apply"
    )
    cruise_speed_mps: float = Field(8.0, gt=0.0, le=30.0, description="fastest horizontal speed commanded")
    max_climb_mps: float = Field(3.0, gt=0.0, le=10.0, description="fastest climb commanded")
    max_descent_mps: float = Field(2.0, gt=0.0, le=10.0, description="fastest descent commanded")
    braking_accel_mps2: float = Field(
        1.0, gt=0.0, le=10.0, description="deceleration assumed for the vehicle (keep below its real one)"
    )
    command_accel_mps2: float = Field(
        2.0, gt=0.0, le=20.0, description="fastest change of the commanded velocity (keep below the vehicle's)"
    )
    position_gain: float = Field(
        0.5, gt=0.0, le=5.0, description="velocity per metre of error when following a position setpoint (1/s)"
    )
    margin_m: float = Field(5.0, ge=0.0, le=100.0, description="buffer kept inside every distance limit")
    speed_margin_mps: float = Field(
        0.3, ge=0.0, le=5.0, description="buffer kept below the approach speed limit"
    )
    angle_margin_deg: float = Field(5.0, ge=0.0, le=45.0, description="buffer kept below the approach angle")
    retreat_speed_mps: float = Field(3.0, gt=0.0, le=20.0, description="speed of moving away during a retreat")
    retreat_climb_m: float = Field(
        10.0, ge=0.0, le=200.0, description="a retreat climbs to min_agl_m plus this before moving away"
    )

    @model_validator(mode="after")
    def _consistent(self) -> "StandoffConfig":
        if self.min_agl_m + 2 * self.margin_m >= self.max_agl_m:
            raise ValueError(
                f"min_agl_m + 2*margin_m ({self.min_agl_m + 2 * self.margin_m}) "
                f"must be below max_agl_m ({self.max_agl_m})"
            )
        if self.speed_margin_mps >= self.max_approach_speed_mps:
            raise ValueError("speed_margin_mps must be below max_approach_speed_mps")
        if self.angle_margin_deg >= self.max_approach_angle_deg:
            raise ValueError("angle_margin_deg must be below max_approach_angle_deg")
        return self


@dataclass(frozen=True)
class GovernorVerdict:
    """The setpoint to send, what the governor did (pass/limit/retreat/hold) and why."""

    setpoint: Setpoint
    action: str
    reasons: tuple[str, ...]
    proposed: Setpoint


@dataclass(frozen=True)
class _Animal:
    track_id: int
    away: np.ndarray  # unit horizontal vector from the animal to the vehicle
    distance_m: float  # horizontal, less the track's position uncertainty
    closing_mps: float  # the animal's own speed towards the vehicle


@lru_cache(maxsize=64)
def _pairs(count: int) -> tuple[np.ndarray, np.ndarray]:
    return np.triu_indices(count, k=1)


def project_to_halfplanes(target: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray | None:
    """The point closest to ``target`` with a @ v <= b, or None when empty.

    In 2-D the optimum is the target itself, its projection onto one boundary
    line, or a vertex where two lines meet; checking every candidate is exact.
    """
    if np.all(a @ target <= b + _FEASIBILITY_TOLERANCE):
        return target
    norms2 = np.einsum("ij,ij->i", a, a)
    excess = a @ target - b
    projections = target - (excess / norms2)[:, None] * a
    i, j = _pairs(len(b))
    det = a[i, 0] * a[j, 1] - a[i, 1] * a[j, 0]
    ok = np.abs(det) > 1e-12
    i, j, det = i[ok], j[ok], det[ok]
    vertices = np.stack(
        [(b[i] * a[j, 1] - b[j] * a[i, 1]) / det, (a[i, 0] * b[j] - a[j, 0] * b[i]) / det], axis=1
    )
    pts = np.concatenate([projections, vertices])
    feasible = np.all(pts @ a.T <= b + _FEASIBILITY_TOLERANCE, axis=1)
    if not feasible.any():
        return None
    pts = pts[feasible]
    return pts[np.argmin(np.sum((pts - target) ** 2, axis=1))]


def point_in_polygon(point: np.ndarray, polygon: np.ndarray) -> bool:
    """Even-odd rule: does the horizontal ray east of ``point`` cross the edges an odd number of times?"""
    x, y = point
    start, end = polygon, np.roll(polygon, -1, axis=0)
    straddles = (start[:, 1] > y) != (end[:, 1] > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        cross_x = start[:, 0] + (y - start[:, 1]) * (end[:, 0] - start[:, 0]) / (end[:, 1] - start[:, 1])
    return bool(np.count_nonzero(straddles & (x < cross_x)) % 2)


class SafetyGovernor:
    """Turns any proposed setpoint into one that keeps every standoff limit."""

    def __init__(
        self,
        home: LocalFrame,
        config: StandoffConfig | None = None,
        geofence: Sequence[tuple[float, float]] | None = None,
    ) -> None:
        self.home = home
        self.config = config or StandoffConfig()
        self.fence_ne: np.ndarray | None = None
        if geofence is not None:
            if len(geofence) < 3:
                raise ValueError(f"geofence needs at least 3 (lat, lon) vertices, got {len(geofence)}")
            self.fence_ne = np.array([home.to_ned(lat, lon, home.alt_amsl_m)[:2] for lat, lon in geofence])
            self._fence_edges = np.roll(self.fence_ne, -1, axis=0) - self.fence_ne
            self._fence_edge_len2 = np.einsum("ij,ij->i", self._fence_edges, self._fence_edges)
            if np.any(self._fence_edge_len2 <= 0.0):
                raise ValueError("geofence has repeated consecutive vertices")
        angles = np.arange(_SPEED_POLYGON_SIDES) * 2 * math.pi / _SPEED_POLYGON_SIDES
        self._speed_rows = np.stack([np.cos(angles), np.sin(angles)], axis=1)
        self._last_time_s: float | None = None

    def _braking_speed(self, distance_m: float) -> float:
        return math.sqrt(2.0 * self.config.braking_accel_mps2 * max(distance_m, 0.0))

    def filter(self, proposed: Setpoint, state: VehicleState, tracks: Sequence[GeoTrack]) -> GovernorVerdict:
        if not (state.position_valid and not state.stale):
            hold = Setpoint(proposed.time_s, SetpointKind.VELOCITY_NED, 0.0, 0.0, 0.0, proposed.yaw_deg)
            return GovernorVerdict(hold, "hold", ("vehicle position invalid or stale",), proposed)
        cfg = self.config
        step_s = 0.0 if self._last_time_s is None else min(max(state.time_s - self._last_time_s, 0.0), 1.0)
        self._last_time_s = state.time_s
        velocity = np.asarray(state.vel_ned_mps, dtype=np.float64)
        slew = cfg.command_accel_mps2 * step_s if step_s > 0 and np.all(np.isfinite(velocity)) else None
        points = self.home.to_ned_many(
            [state.lat_deg, *(t.lat_deg for t in tracks)],
            [state.lon_deg, *(t.lon_deg for t in tracks)],
            [state.alt_amsl_m, *(t.alt_amsl_m for t in tracks)],
        )
        pos = points[0]
        agl = state.alt_rel_m
        animals = self._animals(tracks, points[1:, :2], pos, state.time_s)
        intruders = [a for a in animals if a.distance_m < cfg.min_distance_m]
        reasons: list[str] = []
        retreat = bool(intruders) or agl < cfg.min_agl_m
        if retreat:
            wanted_h, wanted_down = self._retreat_velocity(intruders, agl, reasons)
        else:
            wanted_h, wanted_down = self._proposed_velocity(proposed, pos)
        speed = float(np.hypot(*wanted_h))
        if speed > cfg.cruise_speed_mps:
            wanted_h = wanted_h * cfg.cruise_speed_mps / speed
        if slew is not None:
            wanted_down = float(np.clip(wanted_down, velocity[2] - slew, velocity[2] + slew))
        down = self._vertical(wanted_down, agl, reasons)
        horizontal = self._horizontal(wanted_h, pos, animals, reasons, None if slew is None else (velocity[:2], slew))
        if horizontal is None:
            reasons.append("no safe horizontal velocity: hovering and climbing")
            horizontal = np.zeros(2)
            down = -self._climb_room(agl)
            retreat = True
        current = velocity[:2] if slew is not None else horizontal
        down = self._limit_descent_angle(down, horizontal, current, animals, reasons)
        setpoint = Setpoint(
            proposed.time_s, SetpointKind.VELOCITY_NED, float(horizontal[0]), float(horizontal[1]), float(down),
            proposed.yaw_deg,
        )
        if retreat:
            action = "retreat"
        elif reasons:
            action = "limit"
        else:
            action = "pass"
        return GovernorVerdict(setpoint, action, tuple(reasons), proposed)

    def _animals(self, tracks: Sequence[GeoTrack], where: np.ndarray, pos: np.ndarray, now_s: float) -> list[_Animal]:
        rel = pos[:2] - where
        dist = np.hypot(rel[:, 0], rel[:, 1])
        animals = []
        for track, offset, d in zip(tracks, rel, dist):
            away = offset / d if d > 1e-6 else np.array([1.0, 0.0])
            course = math.radians(track.course_deg)
            walk = track.ground_speed_mps * np.array([math.cos(course), math.sin(course)])
            # An old fix may have walked on since: widen its uncertainty by how far it could have gone.
            drift = track.ground_speed_mps * max(now_s - track.last_seen_s, 0.0)
            animals.append(_Animal(track.track_id, away, float(d) - track.error_m - drift, float(walk @ away)))
        return animals

    def _proposed_velocity(self, proposed: Setpoint, pos: np.ndarray) -> tuple[np.ndarray, float]:
        if proposed.kind is SetpointKind.VELOCITY_NED:
            return np.array([proposed.north, proposed.east]), proposed.down
        gain = self.config.position_gain
        error = np.array([proposed.north, proposed.east, proposed.down]) - pos
        return gain * error[:2], gain * error[2]

    def _retreat_velocity(self, intruders: list[_Animal], agl: float, reasons: list[str]) -> tuple[np.ndarray, float]:
        cfg = self.config
        for a in intruders:
            reasons.append(f"track {a.track_id} within {cfg.min_distance_m:.0f} m ({a.distance_m:.1f} m)")
        if agl < cfg.min_agl_m:
            reasons.append(f"below {cfg.min_agl_m:.0f} m AGL ({agl:.1f} m)")
        climb_to = min(cfg.min_agl_m + cfg.retreat_climb_m, cfg.max_agl_m - cfg.margin_m)
        if agl < climb_to:
            reasons.append("retreat: climbing first")
            return np.zeros(2), -cfg.max_climb_mps
        away = sum((a.away for a in intruders), np.zeros(2))
        norm = float(np.hypot(*away))
        if norm < 1e-9:
            return np.zeros(2), 0.0
        reasons.append("retreat: moving away")
        return cfg.retreat_speed_mps * away / norm, 0.0

    def _climb_room(self, agl: float) -> float:
        cfg = self.config
        return min(cfg.max_climb_mps, self._braking_speed(cfg.max_agl_m - cfg.margin_m - agl))

    def _vertical(self, down: float, agl: float, reasons: list[str]) -> float:
        cfg = self.config
        floor = cfg.min_agl_m + cfg.margin_m
        ceiling = cfg.max_agl_m - cfg.margin_m
        if agl < floor:
            max_down = -min(cfg.max_climb_mps, cfg.position_gain * (floor - agl) + 0.2)
        else:
            max_down = min(cfg.max_descent_mps, self._braking_speed(agl - floor))
        if agl > ceiling:
            max_up = -min(cfg.max_descent_mps, cfg.position_gain * (agl - ceiling) + 0.2)
        else:
            max_up = self._climb_room(agl)
        if down > max_down:
            reasons.append(f"min {cfg.min_agl_m:.0f} m AGL")
            return max_down
        if -down > max_up:
            reasons.append(f"max {cfg.max_agl_m:.0f} m AGL")
            return -max_up
        return down

    def _horizontal(
        self,
        wanted: np.ndarray,
        pos: np.ndarray,
        animals: list[_Animal],
        reasons: list[str],
        slew: tuple[np.ndarray, float] | None,
    ) -> np.ndarray | None:
        cfg = self.config
        speed_cap = cfg.cruise_speed_mps * math.cos(math.pi / _SPEED_POLYGON_SIDES)
        rows = [self._speed_rows]
        bounds = [np.full(_SPEED_POLYGON_SIDES, speed_cap)]
        labels = ["speed limit"] * _SPEED_POLYGON_SIDES
        approach = cfg.max_approach_speed_mps - cfg.speed_margin_mps
        for a in animals:
            clearance = a.distance_m - cfg.min_distance_m - cfg.margin_m
            if a.distance_m < cfg.min_distance_m:
                standoff = -max(a.closing_mps, 0.0)
            else:
                standoff = self._braking_speed(clearance) - a.closing_mps
            # Relative closing speed brakes to the approach limit by the zone's edge.
            walking_in = max(a.closing_mps, 0.0)
            to_zone = a.distance_m - cfg.approach_zone_m
            zone = math.sqrt((approach + walking_in) ** 2 + self._braking_speed(to_zone) ** 2) - walking_in
            limit = min(standoff, zone)
            if limit < cfg.cruise_speed_mps:
                rows.append(-a.away[None, :])
                bounds.append(np.array([limit]))
                labels.append(f"standoff track {a.track_id}")
        if self.fence_ne is not None:
            self._fence_constraints(pos[:2], rows, bounds, labels)
        a_mat = np.concatenate(rows)
        b_vec = np.concatenate(bounds)
        if slew is None:
            result = project_to_halfplanes(wanted, a_mat, b_vec)
        else:
            # Keep the command within what the vehicle can follow in one step, so that
            # its real velocity meets the same constraints. When a limit tightens faster
            # than that, command the safe velocity nearest the current one: the vehicle
            # then spends its whole acceleration on the correction.
            current, radius = slew
            slew_b = self._speed_rows @ current + radius * math.cos(math.pi / _SPEED_POLYGON_SIDES)
            result = project_to_halfplanes(
                wanted, np.concatenate([a_mat, self._speed_rows]), np.concatenate([b_vec, slew_b])
            )
            if result is None:
                result = project_to_halfplanes(current, a_mat, b_vec)
        if result is None:
            return None
        active = a_mat @ result >= b_vec - 1e-6
        if np.abs(result - wanted).max() > 1e-6:
            reasons.extend(dict.fromkeys(label for label, on in zip(labels, active) if on))
        return result

    def _fence_constraints(self, here: np.ndarray, rows: list, bounds: list, labels: list) -> None:
        cfg = self.config
        start, edge = self.fence_ne, self._fence_edges
        t = np.clip(np.einsum("ij,ij->i", here - start, edge) / self._fence_edge_len2, 0.0, 1.0)
        offset = here - (start + t[:, None] * edge)
        gap = np.hypot(offset[:, 0], offset[:, 1])
        keep = gap > 1e-6
        offset, gap = offset[keep], gap[keep]
        if point_in_polygon(here, self.fence_ne):
            inward = offset / gap[:, None]
            braking = np.sqrt(2.0 * cfg.braking_accel_mps2 * np.maximum(gap - cfg.margin_m, 0.0))
            limit = np.where(gap < cfg.margin_m, -cfg.position_gain * (cfg.margin_m - gap), braking)
        else:
            inward = -offset / gap[:, None]
            limit = np.full(len(gap), -cfg.retreat_speed_mps)
        near = limit < cfg.cruise_speed_mps
        if near.any():
            rows.append(-inward[near])
            bounds.append(limit[near])
            labels.extend(["geofence"] * int(near.sum()))

    def _limit_descent_angle(
        self, down: float, horizontal: np.ndarray, current: np.ndarray, animals: list[_Animal], reasons: list[str]
    ) -> float:
        cfg = self.config
        # Start limiting early enough to shed the fastest descent before the zone's edge.
        stop_s = cfg.max_descent_mps / cfg.command_accel_mps2
        reach = cfg.approach_zone_m + cfg.margin_m
        near = any(a.distance_m <= reach + (cfg.cruise_speed_mps + max(a.closing_mps, 0.0)) * stop_s for a in animals)
        if down <= 0.0 or not near:
            return down
        steepest = math.tan(math.radians(cfg.max_approach_angle_deg - cfg.angle_margin_deg))
        # While the vehicle turns from its current velocity to the command, its
        # horizontal speed can dip to the segment's closest approach to zero.
        change = horizontal - current
        t = float(np.clip(-(current @ change) / max(change @ change, 1e-12), 0.0, 1.0))
        allowed = steepest * float(np.hypot(*(current + t * change)))
        if down > allowed:
            reasons.append(f"approach angle {cfg.max_approach_angle_deg:.0f} deg")
            return allowed
        return down
