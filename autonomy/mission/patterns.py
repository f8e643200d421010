"""Flight-path geometry in the home NED frame: search sweeps, stations and orbits."""

from __future__ import annotations

import math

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
