"""The SafetyGovernor: the only path from mission logic to offboard setpoints.

Every output is a VELOCITY_NED setpoint, so the speed limits hold for whatever
the governor sends. Position proposals become a proportional velocity towards
the target. Each limit is a constraint on the next horizontal velocity: near a
distance limit the allowed closing speed follows a braking curve
sqrt(2 * a * clearance) for an assumed deceleration ``a`` below the vehicle's
real one, so the vehicle can always stop before the limit. The governor picks
the velocity closest to the proposal that meets every constraint and the speed
limit (an exact 2-D projection onto half-planes and discs).

Those constraints look one step ahead; animals closing in from several sides
can leave no velocity that meets them all a few seconds later. So whenever an
animal is within reach, the governor also checks that after the chosen step an
escape (``autonomy.escape``) would still keep out of every animal's worst-case
disc, for ever after. When none would, it escapes: the heading that keeps the
largest predicted distance to every animal, at the fastest speed the approach
limits allow. When no velocity meets every constraint now, it escapes the same
way and climbs towards the ceiling as well.

Animals are remembered: an unseen animal's keep-out grows with the time since
it was seen times its species' top speed (up to ``memory_growth_cap_m``), and a
track whose speed or course is unknown (NaN) is taken to run at that top speed
straight at the vehicle. With a terrain model, height above ground is measured
from the highest ground under the vehicle and along its velocity.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Sequence

import numpy as np

from autonomy.escape import EscapePlanner, Threats
from autonomy.geo import LocalFrame
from autonomy.plane_geometry import Polygon, closest_point, point_in_polygon
from autonomy.standoff_config import StandoffConfig, TopSpeeds
from autonomy.types import GeoTrack, Setpoint, SetpointKind, VehicleState

if TYPE_CHECKING:
    from autonomy.geotag import Terrain

__all__ = ["GovernorVerdict", "SafetyGovernor", "StandoffConfig", "TopSpeeds", "point_in_polygon"]

_FIRST_STEP_S = 0.1  # the step assumed before a second call shows the control period
# Look-ahead ground samples this far apart, so a knoll or rock outcrop wider than this is seen wherever
# it lies on the path (5 samples over 10 s at cruise speed left 20 m gaps).
_TERRAIN_SPACING_M = 5.0
_WGS84_A = 6378137.0
_WGS84_E2 = 6.69437999014e-3


@dataclass(frozen=True)
class GovernorVerdict:
    """The setpoint to send, what the governor did (pass/limit/retreat/hold) and why."""

    setpoint: Setpoint
    action: str
    reasons: tuple[str, ...]
    proposed: Setpoint


@dataclass(frozen=True)
class _Animals:
    """Every animal the governor avoids, one row each, in the home NE frame."""

    track_id: np.ndarray  # (N,)
    centre: np.ndarray  # (N, 2) where each was last placed
    away: np.ndarray  # (N, 2) unit horizontal vector from the animal to the vehicle
    distance_m: np.ndarray  # (N,) horizontal, less the track's position uncertainty and memory growth
    reach_m: np.ndarray  # (N,) that uncertainty plus growth
    closing_mps: np.ndarray  # (N,) the animal's own speed towards the vehicle
    speed_mps: np.ndarray  # (N,) its speed in any direction


@dataclass(frozen=True)
class _FenceView:
    """The geofence seen from one point."""

    here: np.ndarray
    gap_m: float  # distance to the nearest edge: positive inside, negative outside
    foot: np.ndarray  # (E, 2) nearest point of each edge
    edge_gap_m: np.ndarray  # (E,) distance to each edge

    @classmethod
    def of(cls, fence: Polygon, here: np.ndarray) -> "_FenceView":
        foot, gap = fence.nearest_on_edges(here[None, :])
        inside = bool(fence.contains(here[None, :])[0])
        return cls(here, float(gap.min()) if inside else -float(gap.min()), foot[0], gap[0])

    @property
    def inwards(self) -> np.ndarray:
        """Unit vector to the nearest point of the fence (inwards, from outside)."""
        k = int(np.argmin(self.edge_gap_m))
        return (self.foot[k] - self.here) / max(float(self.edge_gap_m[k]), 1e-9)


def _toward(current: np.ndarray, target: np.ndarray, step: float) -> np.ndarray:
    change = target - current
    size = float(np.hypot(*change))
    return target if size <= step else current + change * (step / size)


class SafetyGovernor:
    """Turns any proposed setpoint into one that keeps every standoff limit.

    ``terrain`` (``autonomy.geotag.Terrain``: ``ground_amsl_m(lat, lon)``, e.g. a
    ``DemTerrain``) gives the ground height; without it the ground is the flat
    plane through home and height above ground is ``alt_rel_m``.
    """

    def __init__(
        self,
        home: LocalFrame,
        config: StandoffConfig | None = None,
        geofence: Sequence[tuple[float, float]] | None = None,
        terrain: Terrain | None = None,
    ) -> None:
        self.home = home
        self.config = config or StandoffConfig()
        self.terrain = terrain
        self.fence_ne: np.ndarray | None = None
        self._fence: Polygon | None = None
        if geofence is not None:
            if len(geofence) < 3:
                raise ValueError(f"geofence needs at least 3 (lat, lon) vertices, got {len(geofence)}")
            self.fence_ne = np.array([home.to_ned(lat, lon, home.alt_amsl_m)[:2] for lat, lon in geofence])
            try:
                self._fence = Polygon(self.fence_ne)
            except ValueError as exc:
                raise ValueError(f"geofence: {exc}") from None
        cfg = self.config
        self.planner = EscapePlanner(
            cfg.min_distance_m, cfg.cruise_speed_mps, cfg.braking_accel_mps2, cfg.margin_m, self._fence
        )
        self._last_time_s: float | None = None

    def remembers(self, track: GeoTrack, now_s: float) -> bool:
        """Whether ``track`` is still to be avoided at ``now_s``: seen within ``memory_s``."""
        return now_s - track.last_seen_s <= self.config.memory_s

    def keep_out_m(self, tracks: Sequence[GeoTrack], now_s: float) -> np.ndarray:
        """Per track, the horizontal radius around its last fix that the vehicle is kept out of at ``now_s``."""
        return self.config.min_distance_m + self.config.margin_m + self._reach(tracks, now_s)

    def _reach(self, tracks: Sequence[GeoTrack], now_s: float) -> np.ndarray:
        """Each fix's uncertainty, widened by how far the animal could have gone since (an old fix may have
        walked on)."""
        cfg = self.config
        top = np.array([cfg.top_speed_mps.of(t.species) for t in tracks])
        elapsed = np.maximum(now_s - np.array([t.last_seen_s for t in tracks]), 0.0)
        return np.array([t.error_m for t in tracks]) + np.minimum(top * elapsed, cfg.memory_growth_cap_m)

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
        velocity_known = bool(np.all(np.isfinite(velocity)))
        slew = cfg.command_accel_mps2 * step_s if step_s > 0 and velocity_known else None
        moving = velocity[:2] if velocity_known else np.zeros(2)
        points = self.home.to_ned_many(
            [state.lat_deg, *(t.lat_deg for t in tracks)],
            [state.lon_deg, *(t.lon_deg for t in tracks)],
            [state.alt_amsl_m, *(t.alt_amsl_m for t in tracks)],
        )
        pos = points[0]
        reasons: list[str] = []
        floor_agl, ceiling_agl = self._heights(state, moving, reasons)
        animals = self._animals(tracks, points[1:, :2], pos, state.time_s)
        standoff_limit, zone_limit = self._limits(animals)
        threats = Threats(animals.centre, animals.reach_m, animals.speed_mps, zone_limit)
        fence = None if self._fence is None else _FenceView.of(self._fence, pos[:2])
        fence_gap = math.inf if fence is None else fence.gap_m
        intruders = animals.distance_m < cfg.min_distance_m
        retreat = bool(intruders.any()) or floor_agl < cfg.min_agl_m or fence_gap < 0.0
        if intruders.any() or floor_agl < cfg.min_agl_m:
            wanted_h, wanted_down = self._retreat_velocity(
                animals, intruders, pos[:2], moving, threats, fence_gap, floor_agl, reasons
            )
        else:
            wanted_h, wanted_down = self._proposed_velocity(proposed, pos)
            if fence_gap < 0.0:
                reasons.extend(("geofence", "outside: heading for the nearest point inside"))
                wanted_h = cfg.cruise_speed_mps * fence.inwards
        speed = float(np.hypot(*wanted_h))
        if speed > cfg.cruise_speed_mps:
            wanted_h = wanted_h * cfg.cruise_speed_mps / speed
            reasons.append("speed limit")
        if slew is not None:
            wanted_down = float(np.clip(wanted_down, velocity[2] - slew, velocity[2] + slew))
        down = self._vertical(wanted_down, floor_agl, ceiling_agl, reasons)
        horizontal = self._horizontal(
            wanted_h,
            pos,
            fence,
            animals,
            np.minimum(standoff_limit, zone_limit),
            reasons,
            None if slew is None else (velocity[:2], slew),
        )
        trapped = horizontal is None
        if trapped:
            reasons.append("no safe horizontal velocity")
        elif not intruders.any() and not self._escape_remains(horizontal, pos[:2], moving, step_s, threats, fence_gap):
            reasons.append("an escape would close")
            horizontal = None
        if horizontal is None:
            escape = self.planner.best(pos[:2], moving, threats, fence_gap, wanted_h)
            horizontal = escape.velocity
            if trapped:  # and climbing towards the ceiling: the height is all the distance left to gain
                down = max(-self._climb_room(ceiling_agl), velocity[2] - slew if slew is not None else -math.inf)
            reasons.append(
                f"escaping at {np.hypot(*horizontal):.1f} m/s{' and climbing' if trapped else ''} "
                f"(predicted clearance {escape.clearance_m:.1f} m)"
            )
            if slew is not None:
                horizontal = _toward(velocity[:2], horizontal, slew)
            retreat = True
        current = velocity[:2] if slew is not None else horizontal
        down = self._limit_descent_angle(down, horizontal, current, animals, reasons)
        setpoint = Setpoint(
            proposed.time_s,
            SetpointKind.VELOCITY_NED,
            float(horizontal[0]),
            float(horizontal[1]),
            float(down),
            proposed.yaw_deg,
        )
        if retreat:
            action = "retreat"
        elif reasons:
            action = "limit"
        else:
            action = "pass"
        return GovernorVerdict(setpoint, action, tuple(dict.fromkeys(reasons)), proposed)

    def _animals(self, tracks: Sequence[GeoTrack], where: np.ndarray, pos: np.ndarray, now_s: float) -> _Animals:
        cfg = self.config
        rel = pos[:2] - where
        dist = np.hypot(rel[:, 0], rel[:, 1])
        away = np.where(dist[:, None] > 1e-6, rel / np.maximum(dist, 1e-6)[:, None], np.array([1.0, 0.0]))
        top = np.array([cfg.top_speed_mps.of(t.species) for t in tracks])
        speed = np.array([t.ground_speed_mps for t in tracks])
        course = np.radians([t.course_deg for t in tracks])
        known = np.isfinite(speed) & np.isfinite(course)
        walk = np.where(known, speed, 0.0)[:, None] * np.stack([np.cos(course), np.sin(course)], axis=1)
        closing = np.where(known, np.einsum("ij,ij->i", np.where(known[:, None], walk, 0.0), away), top)
        # Unknown velocity is the worst case: the species' top speed, straight at the vehicle.
        speed = np.where(known, speed, top)
        reach = self._reach(tracks, now_s)
        ids = np.array([t.track_id for t in tracks], dtype=np.int64)
        return _Animals(ids, where.reshape(-1, 2), away.reshape(-1, 2), dist - reach, reach, closing, speed)

    def _heights(self, state: VehicleState, moving: np.ndarray, reasons: list[str]) -> tuple[float, float]:
        """Height above ground for the floor (highest ground nearby) and for the ceiling (lowest)."""
        if self.terrain is None:
            return state.alt_rel_m, state.alt_rel_m
        travel_m = float(np.hypot(*moving)) * self.config.terrain_lookahead_s
        samples = math.ceil(travel_m / _TERRAIN_SPACING_M) + 1
        ahead = np.linspace(0.0, self.config.terrain_lookahead_s, samples)[:, None] * moving
        # Offsets of a few hundred metres: the local radii of curvature place them to well under a centimetre.
        lat = math.radians(state.lat_deg)
        w = 1.0 - _WGS84_E2 * math.sin(lat) ** 2
        meridian = _WGS84_A * (1.0 - _WGS84_E2) / w**1.5
        normal = _WGS84_A / math.sqrt(w)
        lats = state.lat_deg + np.degrees(ahead[:, 0] / meridian)
        lons = state.lon_deg + np.degrees(ahead[:, 1] / (normal * math.cos(lat)))
        ground = np.array([self.terrain.ground_amsl_m(float(a), float(o)) for a, o in zip(lats, lons)])
        ground = ground[np.isfinite(ground)]
        if not len(ground):
            reasons.append("no terrain height here: ground taken as the home plane")
            return state.alt_rel_m, state.alt_rel_m
        return state.alt_amsl_m - float(ground.max()), state.alt_amsl_m - float(ground.min())

    def _proposed_velocity(self, proposed: Setpoint, pos: np.ndarray) -> tuple[np.ndarray, float]:
        if proposed.kind is SetpointKind.VELOCITY_NED:
            return np.array([proposed.north, proposed.east]), proposed.down
        gain = self.config.position_gain
        error = np.array([proposed.north, proposed.east, proposed.down]) - pos
        return gain * error[:2], gain * error[2]

    def _retreat_velocity(
        self,
        animals: _Animals,
        intruders: np.ndarray,
        here: np.ndarray,
        moving: np.ndarray,
        threats: Threats,
        fence_gap: float,
        agl: float,
        reasons: list[str],
    ) -> tuple[np.ndarray, float]:
        cfg = self.config
        for track_id, distance in zip(animals.track_id[intruders], animals.distance_m[intruders]):
            reasons.append(f"track {track_id} within {cfg.min_distance_m:.0f} m ({distance:.1f} m)")
        if agl < cfg.min_agl_m:
            reasons.append(f"below {cfg.min_agl_m:.0f} m AGL ({agl:.1f} m)")
        climb_to = min(cfg.min_agl_m + cfg.retreat_climb_m, cfg.max_agl_m - cfg.margin_m)
        if agl < climb_to:
            reasons.append("retreat: climbing first")
            return np.zeros(2), -cfg.max_climb_mps
        reasons.append("retreat: moving away")
        away = animals.away[intruders].sum(axis=0)
        heading = self.planner.best(here, moving, threats, fence_gap, cfg.retreat_speed_mps * away).velocity
        # Never zero: every candidate flies at least the approach limit, which the config keeps positive.
        return cfg.retreat_speed_mps * heading / float(np.hypot(*heading)), 0.0

    def _climb_room(self, agl: float) -> float:
        cfg = self.config
        return min(cfg.max_climb_mps, self._braking_speed(cfg.max_agl_m - cfg.margin_m - agl))

    def _vertical(self, down: float, floor_agl: float, ceiling_agl: float, reasons: list[str]) -> float:
        cfg = self.config
        floor = cfg.min_agl_m + cfg.margin_m
        ceiling = cfg.max_agl_m - cfg.margin_m
        if floor_agl < floor:
            max_down = -min(cfg.max_climb_mps, cfg.position_gain * (floor - floor_agl) + 0.2)
        else:
            max_down = min(cfg.max_descent_mps, self._braking_speed(floor_agl - floor))
        if ceiling_agl > ceiling:
            max_up = -min(cfg.max_descent_mps, cfg.position_gain * (ceiling_agl - ceiling) + 0.2)
        else:
            max_up = self._climb_room(ceiling_agl)
        # Where the ground nearby differs by more than the band between them, the floor wins.
        max_up = max(max_up, -max_down)
        if down > max_down:
            reasons.append(f"min {cfg.min_agl_m:.0f} m AGL")
            return max_down
        if -down > max_up:
            # The ceiling's braking distance, or merely the climb rate, whichever binds, named as such.
            ceiling_binds = max_up < cfg.max_climb_mps
            reasons.append(
                f"max {cfg.max_agl_m:.0f} m AGL" if ceiling_binds else f"max climb {cfg.max_climb_mps:g} m/s"
            )
            return -max_up
        return down

    def _limits(self, animals: _Animals) -> tuple[np.ndarray, np.ndarray]:
        """The fastest the vehicle may fly towards each animal: for the standoff, and for the approach limits."""
        cfg = self.config
        a = cfg.braking_accel_mps2
        closing = animals.closing_mps
        clearance = animals.distance_m - cfg.min_distance_m - cfg.margin_m
        standoff = np.where(
            animals.distance_m < cfg.min_distance_m,
            -np.maximum(closing, 0.0),
            np.sqrt(2.0 * a * np.maximum(clearance, 0.0)) - closing,
        )
        # Relative closing speed brakes to the approach limit by the zone's edge.
        approach = cfg.max_approach_speed_mps - cfg.speed_margin_mps
        walking_in = np.maximum(closing, 0.0)
        to_zone = np.maximum(animals.distance_m - cfg.approach_zone_m, 0.0)
        zone = np.sqrt((approach + walking_in) ** 2 + 2.0 * a * to_zone) - walking_in
        return standoff, zone

    def _horizontal(
        self,
        wanted: np.ndarray,
        pos: np.ndarray,
        fence: _FenceView | None,
        animals: _Animals,
        limit: np.ndarray,
        reasons: list[str],
        slew: tuple[np.ndarray, float] | None,
    ) -> np.ndarray | None:
        cfg = self.config
        binding = limit < cfg.cruise_speed_mps
        rows, bounds = [-animals.away[binding]], [limit[binding]]
        labels = [f"standoff track {track_id}" for track_id in animals.track_id[binding]]
        if fence is not None:
            self._fence_constraints(pos[:2], fence, rows, bounds, labels)
        a_mat = np.concatenate(rows)
        b_vec = np.concatenate(bounds)
        speed_disc = (np.zeros(2), cfg.cruise_speed_mps)
        if slew is None:
            result = closest_point(wanted, a_mat, b_vec, [speed_disc])
        else:
            # Keep the command within what the vehicle can follow in one step, so that
            # its real velocity meets the same constraints. When a limit tightens faster
            # than that, turn towards the safe velocity nearest the current one at that
            # rate: the braking curves assume a gentler deceleration, and a command that
            # never jumps keeps the real velocity on it (the descent angle included).
            current, radius = slew
            result = closest_point(wanted, a_mat, b_vec, [speed_disc, (current, radius)])
            if result is None:
                nearest = closest_point(current, a_mat, b_vec, [speed_disc])
                result = None if nearest is None else _toward(current, nearest, radius)
        if result is None:
            return None
        if np.abs(result - wanted).max() > 1e-6:
            active = a_mat @ result >= b_vec - 1e-6
            if np.hypot(*result) >= cfg.cruise_speed_mps - 1e-6:
                reasons.append("speed limit")
            reasons.extend(dict.fromkeys(label for label, on in zip(labels, active) if on))
        return result

    def _fence_constraints(self, here: np.ndarray, fence: _FenceView, rows: list, bounds: list, labels: list) -> None:
        cfg = self.config
        if fence.gap_m < 0.0:
            # Head for the nearest point inside: one demand, which the speed limit can always meet
            # (every edge demanding its own inward speed cannot be met against a far corner).
            rows.append(-fence.inwards[None, :])
            bounds.append(np.array([-cfg.retreat_speed_mps]))
            labels.append("geofence")
            return
        keep = fence.edge_gap_m > 1e-6
        offset, gap = here - fence.foot[keep], fence.edge_gap_m[keep]
        inward = offset / gap[:, None]
        braking = np.sqrt(2.0 * cfg.braking_accel_mps2 * np.maximum(gap - cfg.margin_m, 0.0))
        limit = np.where(gap < cfg.margin_m, -cfg.position_gain * (cfg.margin_m - gap), braking)
        near = limit < cfg.cruise_speed_mps
        if near.any():
            rows.append(-inward[near])
            bounds.append(limit[near])
            labels.extend(["geofence"] * int(near.sum()))

    def _escape_remains(
        self,
        horizontal: np.ndarray,
        here: np.ndarray,
        moving: np.ndarray,
        step_s: float,
        threats: Threats,
        fence_gap: float,
    ) -> bool:
        """After one step at ``horizontal``, could the vehicle still escape every animal (and stay inside the fence)?"""
        dt = step_s if step_s > 0 else _FIRST_STEP_S
        after = here + 0.5 * (moving + horizontal) * dt
        return self.planner.viable(after, horizontal, threats.advanced(dt), fence_gap, min(fence_gap, 0.0))

    def _limit_descent_angle(
        self, down: float, horizontal: np.ndarray, current: np.ndarray, animals: _Animals, reasons: list[str]
    ) -> float:
        cfg = self.config
        # Start limiting early enough to shed the fastest descent before the zone's edge.
        stop_s = cfg.max_descent_mps / cfg.command_accel_mps2
        reach = cfg.approach_zone_m + cfg.margin_m
        near = np.any(
            animals.distance_m <= reach + (cfg.cruise_speed_mps + np.maximum(animals.closing_mps, 0.0)) * stop_s
        )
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
