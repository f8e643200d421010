"""Herd motion: each animal walks, grazes or runs, held together by cohesion.

Every animal steers towards a desired velocity made of the herd's travel
velocity (for its current behaviour), a pull towards the herd centre and a
push away from mates that stand too close. Behaviours switch at random with
probabilities set by the herd's dominant behaviour. All randomness comes from
one generator, so a seed fixes the whole motion.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim.scenario import HerdConfig
from sim.world.species import SPECIES

BEHAVIOURS = ("graze", "walk", "run")
# Probability of each behaviour (graze, walk, run) given the herd's dominant one.
_BEHAVIOUR_MIX = {
    "graze": (0.8, 0.2, 0.0),
    "walk": (0.1, 0.9, 0.0),
    "run": (0.0, 0.1, 0.9),
}
_SWITCH_RATE_HZ = 1.0 / 8.0
_GOAL_REACHED_M = 4.0
_STRAY_FRACTION = 0.8  # a grazer this far out (relative to the herd radius) walks back to the herd


@dataclass(frozen=True)
class AnimalState:
    """One animal at one instant. ``up_m`` is the height of its drawn back above the ground."""

    animal_id: int
    species: str
    coco_class: int
    east_m: float
    north_m: float
    up_m: float
    heading_deg: float
    behaviour: str
    speed_m_s: float
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    distance_m: float = 0.0  # walked since the start: the phase of its gait


class HerdSimulation:
    """The positions, headings and behaviours of every animal in every herd."""

    def __init__(self, herds: list[HerdConfig], rng: np.random.Generator):
        self._rng = rng
        self._herds = list(herds)
        herd_of, species = [], []
        positions, headings = [], []
        for index, herd in enumerate(herds):
            spec = SPECIES[herd.species]
            points = _scatter(rng, herd.count, herd.spread_m, spec.spacing_m)
            positions.append(points + np.array([herd.center_east_m, herd.center_north_m]))
            travel = self._travel_heading(herd, positions[-1].mean(axis=0))
            headings.append(travel + rng.normal(0.0, 20.0 if herd.behaviour == "graze" else 8.0, herd.count))
            herd_of += [index] * herd.count
            species += [herd.species] * herd.count
        self.positions = np.concatenate(positions)
        self.headings_deg = np.mod(np.concatenate(headings), 360.0)
        self.herd_of = np.array(herd_of)
        self.species = tuple(species)
        mixes = np.array([_BEHAVIOUR_MIX[self._herds[h].behaviour] for h in self.herd_of])
        self.behaviour = np.array([rng.choice(3, p=m) for m in mixes])
        self.speeds = np.array([self._gait_speed(i, b) for i, b in enumerate(self.behaviour)])
        self.walked_m = np.zeros(len(self.species))
        self._wander = rng.uniform(0.0, 360.0, len(self.species))
        self._arrived = np.zeros(len(herds), bool)

    @staticmethod
    def _travel_heading(herd: HerdConfig, centre: np.ndarray) -> float:
        if herd.goal_east_m is None:
            return herd.heading_deg
        d = np.array([herd.goal_east_m, herd.goal_north_m]) - centre
        return math.degrees(math.atan2(d[0], d[1])) % 360.0

    def _gait_speed(self, animal: int, behaviour: int) -> float:
        herd = self._herds[self.herd_of[animal]]
        spec = SPECIES[self.species[animal]]
        travel = herd.speed_m_s
        if behaviour == 0:
            return spec.graze_speed_m_s
        if behaviour == 1:
            return travel if (travel is not None and herd.behaviour == "walk") else spec.walk_speed_m_s
        return travel if (travel is not None and herd.behaviour == "run") else spec.run_speed_m_s

    def step(self, dt_s: float) -> None:
        if dt_s <= 0.0:
            raise ValueError(f"dt_s must be positive, got {dt_s}")
        rng = self._rng
        count = len(self.species)
        switch = rng.random(count) < 1.0 - math.exp(-_SWITCH_RATE_HZ * dt_s)
        for animal in np.nonzero(switch)[0]:
            herd = self.herd_of[animal]
            mix = (1.0, 0.0, 0.0) if self._arrived[herd] else _BEHAVIOUR_MIX[self._herds[herd].behaviour]
            self.behaviour[animal] = rng.choice(3, p=mix)
        self._wander += rng.normal(0.0, 25.0 * math.sqrt(dt_s), count)

        desired = np.zeros((count, 2))
        for index, herd in enumerate(self._herds):
            members = self.herd_of == index
            centre = self.positions[members].mean(axis=0)
            if herd.goal_east_m is not None and not self._arrived[index]:
                goal = np.array([herd.goal_east_m, herd.goal_north_m])
                if np.linalg.norm(goal - centre) < _GOAL_REACHED_M:
                    self._arrived[index] = True
                    self.behaviour[members] = 0
            travel = math.radians(self._travel_heading(herd, centre))
            direction = np.array([math.sin(travel), math.cos(travel)])
            spec = SPECIES[herd.species]
            spread = max(herd.spread_m, spec.spacing_m * math.sqrt(herd.count))
            for animal in np.nonzero(members)[0]:
                to_centre = centre - self.positions[animal]
                if self.behaviour[animal] == 0 and np.linalg.norm(to_centre) > _STRAY_FRACTION * spread:
                    self.behaviour[animal] = 1
                behaviour = self.behaviour[animal]
                speed = self._gait_speed(animal, behaviour)
                if behaviour == 0 or self._arrived[index]:
                    wander = math.radians(self._wander[animal])
                    heading = np.array([math.sin(wander), math.cos(wander)])
                else:
                    heading = direction
                cohesion = (
                    to_centre
                    * min(1.0, 0.6 * np.linalg.norm(to_centre) / spread)
                    / max(np.linalg.norm(to_centre), 1e-6)
                )
                desired[animal] = heading * speed + cohesion * max(speed, spec.walk_speed_m_s * 0.5)
            desired[members] += self._separation(np.nonzero(members)[0], spec.spacing_m)

        self._steer(desired, dt_s)

    def _separation(self, members: np.ndarray, spacing_m: float) -> np.ndarray:
        points = self.positions[members]
        offsets = points[:, None, :] - points[None, :, :]
        distance = np.linalg.norm(offsets, axis=-1) + np.eye(len(points)) * 1e9
        push = np.clip(spacing_m - distance, 0.0, None) / spacing_m
        return (offsets / distance[..., None] * push[..., None]).sum(axis=1) * 1.5

    def _steer(self, desired: np.ndarray, dt_s: float) -> None:
        target_speed = np.linalg.norm(desired, axis=1)
        target_heading = np.degrees(np.arctan2(desired[:, 0], desired[:, 1]))
        turn_rate = np.array([SPECIES[s].turn_rate_deg_s for s in self.species])
        moving = target_speed > 0.03
        error = (target_heading - self.headings_deg + 180.0) % 360.0 - 180.0
        turn = np.clip(error, -turn_rate * dt_s, turn_rate * dt_s)
        self.headings_deg = np.where(moving, (self.headings_deg + turn) % 360.0, self.headings_deg)
        accel = 1.5 * dt_s
        self.speeds += np.clip(target_speed - self.speeds, -accel * 2, accel)
        # Animals move mostly along their heading: they turn before they go.
        alignment = np.clip(np.cos(np.radians(error)), 0.0, 1.0)
        heading = np.radians(self.headings_deg)
        velocity = np.column_stack([np.sin(heading), np.cos(heading)]) * (self.speeds * alignment)[:, None]
        self.positions = self.positions + velocity * dt_s
        self.walked_m += self.speeds * alignment * dt_s

    def behaviour_names(self) -> tuple[str, ...]:
        return tuple(BEHAVIOURS[b] for b in self.behaviour)


def _scatter(rng: np.random.Generator, count: int, radius: float, spacing: float) -> np.ndarray:
    """Points in a disc, keeping about ``spacing`` apart where the disc allows."""
    points: list[np.ndarray] = []
    min_distance = min(spacing, radius * 1.6 / math.sqrt(count))
    attempts = 0
    while len(points) < count:
        r, a = radius * math.sqrt(rng.random()), rng.uniform(0.0, 2.0 * math.pi)
        candidate = np.array([r * math.sin(a), r * math.cos(a)])
        attempts += 1
        if attempts > 200 * count or all(np.linalg.norm(candidate - p) >= min_distance for p in points):
            points.append(candidate)
    return np.array(points)
