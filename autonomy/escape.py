"""Escape planning for the SafetyGovernor: the way out when the limits close in.

A candidate escape turns the vehicle onto one heading at the fastest speed the
approach limits allow on it, accelerating at ``braking_accel_mps2`` (below the
vehicle's real acceleration). Every animal is a disc around where it was last
seen, of radius ``min_distance_m`` plus its position uncertainty, growing at
the animal's speed in every direction: wherever it actually runs, it stays in
its disc. A candidate's clearance is the smallest predicted gap between the
vehicle and any disc over the horizon (long enough to reach full speed, and
then some), a disc the vehicle is already in counting by how much deeper it
would go; its lasting clearance also counts flying on straight for ever after
the horizon, which no disc growing as fast as the vehicle flies allows. Its
fence gap is the smallest predicted distance inside the fence over the horizon.

The best escape is chosen in order of priority: animals first (the lasting
clearance, then the clearance, each counted as equal once beyond ``margin_m``),
then the fence (likewise), then the candidate nearest the velocity the mission
wanted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from autonomy.plane_geometry import Polygon, closest_run_on

_HEADINGS = 48
_SAMPLE_S = 1.0
_RUN_ON_S = 4.0  # horizon beyond the time to reach full speed from a standstill
_TIE_M = 0.5  # clearances closer than this count as equal


@dataclass(frozen=True)
class Threats:
    """Every animal the governor avoids, as growing discs in the home NE frame."""

    centre: np.ndarray  # (N, 2) where each was last placed
    reach_m: np.ndarray  # (N,) how far it may already be from there: position error plus memory growth
    speed_mps: np.ndarray  # (N,) how fast its disc grows: its speed, or its species' top speed when unknown
    toward_limit_mps: np.ndarray  # (N,) fastest the vehicle may fly towards it (the approach limits)

    def advanced(self, seconds: float) -> "Threats":
        return Threats(self.centre, self.reach_m + self.speed_mps * seconds, self.speed_mps, self.toward_limit_mps)


@dataclass(frozen=True)
class Escape:
    velocity: np.ndarray  # horizontal NE velocity to command
    clearance_m: float  # predicted smallest gap beyond min_distance_m to any animal (inf without animals)


class EscapePlanner:
    def __init__(
        self, min_distance_m: float, cruise_mps: float, accel_mps2: float, margin_m: float, fence: Polygon | None
    ) -> None:
        self.min_distance_m = min_distance_m
        self.cruise_mps = cruise_mps
        self.accel_mps2 = accel_mps2
        self.margin_m = margin_m
        self.fence = fence
        angles = np.arange(_HEADINGS) * 2 * math.pi / _HEADINGS
        self._headings = np.stack([np.cos(angles), np.sin(angles)], axis=1)
        horizon = cruise_mps / accel_mps2 + _RUN_ON_S
        self._times = np.arange(1, math.ceil(horizon / _SAMPLE_S) + 1) * _SAMPLE_S
        self.horizon_s = float(self._times[-1])

    def _velocities(self, pos: np.ndarray, threats: Threats) -> np.ndarray:
        speed = np.full(_HEADINGS, self.cruise_mps)
        offset = threats.centre - pos
        dist = np.hypot(offset[:, 0], offset[:, 1])
        toward = offset / np.maximum(dist, 1e-9)[:, None]
        closing = self._headings @ toward.T  # (K, N): share of each heading's speed that approaches each animal
        with np.errstate(divide="ignore"):
            allowed = np.where(closing > 1e-9, threats.toward_limit_mps / closing, np.inf)
        if allowed.size:
            speed = np.minimum(speed, allowed.min(axis=1))
        return self._headings * speed[:, None]

    def _travel(self, vel: np.ndarray) -> float:
        """The farthest any path goes within the horizon."""
        return max(float(np.hypot(*vel)), self.cruise_mps) * self.horizon_s

    def _near(self, pos: np.ndarray, vel: np.ndarray, threats: Threats) -> np.ndarray:
        """Which discs some path could come within margin_m of."""
        slack = np.hypot(*(threats.centre - pos).T) - threats.reach_m - self.min_distance_m
        return slack - threats.speed_mps * self.horizon_s - self._travel(vel) < self.margin_m

    def _paths(self, pos: np.ndarray, vel: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """(K, M, 2) positions while accelerating from ``vel`` to each target velocity."""
        change = targets - vel
        ramp = np.maximum(np.hypot(change[:, 0], change[:, 1]) / self.accel_mps2, 1e-9)[:, None]
        t = self._times[None, :]
        s = np.minimum(t, ramp)
        gained = s * s / (2 * ramp) + (t - s)  # integral of the velocity's share of the change
        return pos + vel * t[..., None] + change[:, None, :] * gained[..., None]

    def _score(
        self, pos: np.ndarray, vel: np.ndarray, threats: Threats, fence_gap_m: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Each candidate's velocity, clearance over the horizon, lasting clearance and fence gap.

        The lasting clearance also counts flying on straight after the horizon for ever.
        """
        targets = self._velocities(pos, threats)
        paths = self._paths(pos, vel, targets)
        # A disc that no path can come within margin_m of changes no choice: leave it out.
        near = self._near(pos, vel, threats)
        centre, reach, speed = threats.centre[near], threats.reach_m[near], threats.speed_mps[near]
        clearance = lasting = np.full(len(targets), math.inf)
        if len(centre):
            flat = paths.reshape(-1, 2)
            square = np.einsum("pj,pj->p", flat, flat)[:, None] - 2.0 * flat @ centre.T
            square += np.einsum("nj,nj->n", centre, centre)
            gaps = np.sqrt(np.maximum(square, 0.0)).reshape(*paths.shape[:2], -1)
            # Inside a disc already, what counts is going no deeper: that keeps the escape from
            # trading the discs it is in for one it is not.
            inside = np.minimum(np.hypot(*(centre - pos).T) - reach - self.min_distance_m, 0.0)
            gaps -= reach + self.min_distance_m + inside + speed * self._times[:, None]
            change = targets - vel
            share = np.minimum(self.horizon_s * self.accel_mps2 / np.maximum(np.hypot(*change.T), 1e-9), 1.0)
            final = vel + change * share[:, None]
            beyond = closest_run_on(paths[:, -1, None, :] - centre, final, speed)
            beyond -= reach + self.min_distance_m + inside + speed * self.horizon_s
            clearance = gaps.min(axis=(1, 2))
            lasting = np.minimum(clearance, beyond.min(axis=1))
        travel = self._travel(vel)
        if self.fence is not None and fence_gap_m - travel < self.margin_m:
            fence = self.fence.signed_gap(paths.reshape(-1, 2)).reshape(paths.shape[:2]).min(axis=1)
        else:  # no path can come within margin_m of the fence
            fence = np.full(len(targets), math.inf)
        return targets, clearance, lasting, fence

    def viable(
        self, pos: np.ndarray, vel: np.ndarray, threats: Threats, fence_gap_m: float, fence_floor_m: float
    ) -> bool:
        """Is there still an escape that keeps out of every disc, for ever after the horizon
        too, and keeps ``fence_floor_m`` inside the fence over it?

        ``fence_gap_m`` is the vehicle's distance inside the fence now (negative outside).
        """
        if not self._near(pos, vel, threats).any():
            return True
        _, _, lasting, fence = self._score(pos, vel, threats, fence_gap_m)
        return bool(np.any((lasting >= 0.0) & (fence >= fence_floor_m)))

    def best(
        self, pos: np.ndarray, vel: np.ndarray, threats: Threats, fence_gap_m: float, wanted: np.ndarray
    ) -> Escape:
        targets, clearance, lasting, fence = self._score(pos, vel, threats, fence_gap_m)
        keep = np.ones(len(targets), dtype=bool)
        for score in (lasting, clearance, fence):
            score = np.minimum(score, self.margin_m)
            keep &= score >= score[keep].max() - _TIE_M
        index = np.flatnonzero(keep)[np.argmin(np.hypot(*(targets[keep] - wanted).T))]
        return Escape(targets[index], float(clearance[index]))
