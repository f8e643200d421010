"""Flight-path geometry in the home NED frame: search sweeps, stations, orbits and paths around animals."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from autonomy.mission.profile import SearchConfig, SearchPattern


def lawnmower(centre_ne: np.ndarray, search: SearchConfig) -> list[np.ndarray]:
    """Waypoints of a back-and-forth sweep of a rectangle, legs along ``heading_deg``."""
    if search.pattern is SearchPattern.LOITER:
        return [centre_ne]
    heading = math.radians(search.heading_deg)
    along = np.array([math.cos(heading), math.sin(heading)])
    across = np.array([-along[1], along[0]])
    legs = max(1, int(math.floor(search.width_m / search.spacing_m)) + 1)
    offsets = np.linspace(-search.width_m / 2, search.width_m / 2, legs) if legs > 1 else np.zeros(1)
    points = []
    for k, offset in enumerate(offsets):
        half = search.length_m / 2
        ends = (-half, half) if k % 2 == 0 else (half, -half)
        points.extend(centre_ne + offset * across + end * along for end in ends)
    return points


def station(herd_ne: np.ndarray, vehicle_ne: np.ndarray, standoff_m: float) -> np.ndarray:
    """The point ``standoff_m`` from the herd on the vehicle's side of it."""
    offset = vehicle_ne - herd_ne
    distance = float(np.hypot(*offset))
    direction = offset / distance if distance > 1e-6 else np.array([-1.0, 0.0])
    return herd_ne + standoff_m * direction


def orbit_velocity(
    herd_ne: np.ndarray, vehicle_ne: np.ndarray, radius_m: float, speed_mps: float, clockwise: bool, gain: float
) -> np.ndarray:
    """Horizontal velocity along the circle around the herd, pulled back onto the radius."""
    offset = vehicle_ne - herd_ne
    distance = float(np.hypot(*offset))
    radial = offset / distance if distance > 1e-6 else np.array([-1.0, 0.0])
    # Seen from above with north up and east right, clockwise turns north into east.
    tangent = np.array([-radial[1], radial[0]]) if clockwise else np.array([radial[1], -radial[0]])
    return speed_mps * tangent + gain * (radius_m - distance) * radial


@dataclass(frozen=True)
class KeepOut:
    """A circle in the home NED frame that a planned path stays outside of (an animal's standoff)."""

    north_m: float
    east_m: float
    radius_m: float


_CLEAR_M = 1e-6
_MERGE_SLACK_M = 10.0  # merging overlapping circles may widen the path by this: a herd's many tracks become few


def route_around(
    start_ne: np.ndarray, goal_ne: np.ndarray, keep_outs: Sequence[KeepOut], sides: int = 16
) -> list[np.ndarray]:
    """The shortest path from ``start_ne`` to ``goal_ne`` outside every keep-out circle: its corners, goal last.

    The path runs along a visibility graph whose nodes are the corners of a
    polygon drawn around each circle (its edges touch the circle), so every
    leg stays outside every circle. Circles that overlap closely are first
    replaced by one enclosing them, at most ``_MERGE_SLACK_M`` larger than the
    largest, so that a herd's tracks cost no more than a few circles. A circle
    that holds the start or the goal is shrunk to pass just inside it: the path
    then leaves it (or ends at it) by the shortest way, and the governor keeps
    the standoff there. Without any way round (every corner enclosed), the goal
    is returned as is.
    """
    start, goal = np.asarray(start_ne, float), np.asarray(goal_ne, float)
    if not keep_outs:
        return [goal]
    centres, radii = _enclosing(
        np.array([[k.north_m, k.east_m] for k in keep_outs]), np.array([k.radius_m for k in keep_outs])
    )
    for point in (start, goal):
        radii = np.minimum(radii, np.hypot(*(point - centres).T) - _CLEAR_M)
    keep = radii > 0.0
    centres, radii = centres[keep], radii[keep]
    angles = np.arange(sides) * 2 * math.pi / sides
    ring = np.stack([np.cos(angles), np.sin(angles)], axis=1) / math.cos(math.pi / sides)
    corners = (centres[:, None, :] + (radii[:, None, None] * (1.0 + 1e-6)) * ring[None]).reshape(-1, 2)
    outside = np.all(np.hypot(*(corners[:, None, :] - centres[None]).transpose(2, 0, 1)) >= radii - _CLEAR_M, axis=1)
    nodes = np.concatenate([start[None], goal[None], corners[outside]])
    clear = _clear_legs(nodes, centres, radii)
    path = _shortest(nodes, clear)
    return [nodes[i] for i in path[1:]] if path else [goal]


def _enclosing(centres: np.ndarray, radii: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Circles covering the given ones: each joins the first (largest-first) circle that encloses it, or that
    can be grown to enclose it while staying within ``_MERGE_SLACK_M`` of that circle's first radius."""
    merged_c: list[np.ndarray] = []
    merged_r: list[float] = []
    limit: list[float] = []
    for i in np.argsort(-radii):
        centre, radius = centres[i], float(radii[i])
        for k, (mc, mr) in enumerate(zip(merged_c, merged_r)):
            gap = float(np.hypot(*(centre - mc)))
            if gap + radius <= mr:
                break
            grown = (gap + radius + mr) / 2.0
            if grown <= limit[k]:
                merged_c[k] = mc + (grown - mr) / gap * (centre - mc)
                merged_r[k] = grown
                break
        else:
            merged_c.append(centre)
            merged_r.append(radius)
            limit.append(radius + _MERGE_SLACK_M)
    return np.array(merged_c), np.array(merged_r)


def _clear_legs(nodes: np.ndarray, centres: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """clear[i, j]: the straight leg between nodes i and j keeps outside every circle."""
    leg = nodes[None, :, :] - nodes[:, None, :]
    length2 = np.maximum(np.einsum("ijk,ijk->ij", leg, leg), 1e-12)
    clear = np.ones(length2.shape, bool)
    for centre, radius in zip(centres, radii):
        to_centre = centre - nodes
        t = np.clip(np.einsum("ik,ijk->ij", to_centre, leg) / length2, 0.0, 1.0)
        miss = to_centre[:, None, :] - t[..., None] * leg
        clear &= np.einsum("ijk,ijk->ij", miss, miss) >= (radius - _CLEAR_M) ** 2
    return clear


def _shortest(nodes: np.ndarray, clear: np.ndarray) -> list[int]:
    """Dijkstra from node 0 to node 1 over the clear legs; [] when the goal cannot be reached."""
    count = len(nodes)
    lengths = np.hypot(*(nodes[:, None, :] - nodes[None]).transpose(2, 0, 1))
    cost = np.full(count, math.inf)
    previous = np.full(count, -1)
    done = np.zeros(count, bool)
    cost[0] = 0.0
    while True:
        pending = np.where(done, math.inf, cost)
        node = int(np.argmin(pending))
        if not math.isfinite(pending[node]) or node == 1:
            break
        done[node] = True
        through = cost[node] + lengths[node]
        better = clear[node] & ~done & (through < cost)
        cost[better] = through[better]
        previous[better] = node
    if not math.isfinite(cost[1]):
        return []
    path = [1]
    while path[-1] != 0:
        path.append(int(previous[path[-1]]))
    return path[::-1]
