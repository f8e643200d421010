"""Exact 2-D geometry for the SafetyGovernor: nearest points in convex sets, and polygons."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

_FEASIBILITY_TOLERANCE = 1e-7


@lru_cache(maxsize=64)
def _pairs(count: int) -> tuple[np.ndarray, np.ndarray]:
    return np.triu_indices(count, k=1)


def _line_vertices(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    i, j = _pairs(len(b))
    det = a[i, 0] * a[j, 1] - a[i, 1] * a[j, 0]
    ok = np.abs(det) > 1e-12
    i, j, det = i[ok], j[ok], det[ok]
    return np.stack([(b[i] * a[j, 1] - b[j] * a[i, 1]) / det, (a[i, 0] * b[j] - a[j, 0] * b[i]) / det], axis=1)


def _line_circle_points(a: np.ndarray, b: np.ndarray, centre: np.ndarray, radius: float) -> np.ndarray:
    norms = np.hypot(a[:, 0], a[:, 1])
    unit = a / norms[:, None]
    offset = b / norms - unit @ centre  # signed distance of each line from the centre
    half = np.sqrt(np.maximum(radius**2 - offset**2, 0.0))
    foot = centre + offset[:, None] * unit
    along = np.stack([-unit[:, 1], unit[:, 0]], axis=1) * half[:, None]
    keep = np.abs(offset) <= radius
    return np.concatenate([(foot + along)[keep], (foot - along)[keep]])


def _circle_circle_points(c1: np.ndarray, r1: float, c2: np.ndarray, r2: float) -> np.ndarray:
    gap = c2 - c1
    d = float(np.hypot(*gap))
    if d < 1e-12 or d > r1 + r2 or d < abs(r1 - r2):
        return np.zeros((0, 2))
    along = (d * d + r1 * r1 - r2 * r2) / (2 * d)
    half = np.sqrt(max(r1 * r1 - along * along, 0.0))
    unit = gap / d
    foot = c1 + along * unit
    normal = np.array([-unit[1], unit[0]])
    return np.stack([foot + half * normal, foot - half * normal])


def closest_point(
    target: np.ndarray, a: np.ndarray, b: np.ndarray, discs: list[tuple[np.ndarray, float]]
) -> np.ndarray | None:
    """The point closest to ``target`` with a @ v <= b and inside every (centre, radius) disc, or None.

    The set is convex, so its nearest point has at most two active constraints:
    it is the target itself, its projection onto one boundary, or a point where
    two boundaries meet. Checking every such candidate is exact; a feasible
    projection onto one boundary is nearest in a superset, so it ends the search.
    """
    centres = [np.asarray(c, dtype=np.float64) for c, _ in discs]
    radii = [float(r) for _, r in discs]
    a_t, b_tol = a.T, b + _FEASIBILITY_TOLERANCE

    def feasible(points: np.ndarray) -> np.ndarray:
        ok = np.all(points @ a_t <= b_tol, axis=1)
        for centre, radius in zip(centres, radii):
            offset = points - centre
            ok &= np.einsum("pj,pj->p", offset, offset) <= (radius + _FEASIBILITY_TOLERANCE) ** 2
        return ok

    if feasible(target[None, :])[0]:
        return target
    # The nearest point of a violated constraint's own set, when it meets all the others, is the answer.
    excess = a @ target - b
    violated = excess > 0.0
    singles = [target - (excess / np.einsum("ij,ij->i", a, a))[violated, None] * a[violated]]
    for centre, radius in zip(centres, radii):
        offset = target - centre
        length = float(np.hypot(*offset))
        if length > radius:
            singles.append((centre + radius * offset / length)[None, :])
    points = np.concatenate(singles)
    points = points[feasible(points)]
    if len(points):
        return points[np.argmin(np.sum((points - target) ** 2, axis=1))]
    candidates = [_line_vertices(a, b)]
    for k, (centre, radius) in enumerate(zip(centres, radii)):
        candidates.append(_line_circle_points(a, b, centre, radius))
        for other, other_radius in zip(centres[k + 1 :], radii[k + 1 :]):
            candidates.append(_circle_circle_points(centre, radius, other, other_radius))
    points = np.concatenate(candidates)
    points = points[feasible(points)]
    if not len(points):
        return None
    return points[np.argmin(np.sum((points - target) ** 2, axis=1))]


class Polygon:
    """A closed polygon in the plane, (V, 2) vertices in order; its edges are precomputed."""

    def __init__(self, vertices: np.ndarray) -> None:
        self.vertices = np.asarray(vertices, dtype=np.float64)
        self._end = np.roll(self.vertices, -1, axis=0)
        self._edge = self._end - self.vertices
        self._edge_len2 = np.einsum("ej,ej->e", self._edge, self._edge)
        if np.any(self._edge_len2 <= 0.0):
            raise ValueError("polygon has repeated consecutive vertices")

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Even-odd rule for (P, 2) points: does the ray east of each cross the edges an odd number of times?"""
        x, y = points[:, 0:1], points[:, 1:2]
        start, end = self.vertices, self._end
        straddles = (start[:, 1] > y) != (end[:, 1] > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            cross_x = start[:, 0] + (y - start[:, 1]) * (end[:, 0] - start[:, 0]) / (end[:, 1] - start[:, 1])
        return np.count_nonzero(straddles & (x < cross_x), axis=1) % 2 == 1

    def nearest_on_edges(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For (P, 2) points: the nearest point on each edge (P, E, 2), and its distance (P, E)."""
        t = np.einsum("pej,ej->pe", points[:, None, :] - self.vertices, self._edge) / self._edge_len2
        foot = self.vertices + np.clip(t, 0.0, 1.0)[..., None] * self._edge
        offset = points[:, None, :] - foot
        return foot, np.sqrt(np.einsum("pej,pej->pe", offset, offset))

    def signed_gap(self, points: np.ndarray) -> np.ndarray:
        """Distance of each point to the boundary: positive inside, negative outside."""
        _, gap = self.nearest_on_edges(points)
        return np.where(self.contains(points), 1.0, -1.0) * gap.min(axis=1)


def point_in_polygon(point: np.ndarray, polygon: np.ndarray) -> bool:
    return bool(Polygon(polygon).contains(np.asarray(point, dtype=np.float64)[None, :2])[0])


def closest_run_on(offset: np.ndarray, velocity: np.ndarray, speed: np.ndarray) -> np.ndarray:
    """min over t >= 0 of |offset + velocity t| - speed t, for (K, N, 2) offsets, (K, 2) velocities, (N,) speeds.

    The least distance, less the disc's growth, of a vehicle flying on straight from the horizon:
    minus infinity when the disc grows as fast as the vehicle flies, since it then catches up.
    """
    fast = np.hypot(*velocity.T)[:, None]  # (K, 1)
    unit = velocity / np.maximum(fast, 1e-9)
    along = np.einsum("knj,kj->kn", offset, unit)
    across = np.abs(offset[..., 0] * unit[:, None, 1] - offset[..., 1] * unit[:, None, 0])
    root = np.sqrt(np.maximum(fast**2 - speed**2, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        turn = speed * across / root  # the along-track position where the gap stops shrinking
        passing = (across * root + speed * along) / fast
    least = np.where(along >= turn, np.hypot(along, across), passing)
    return np.where(fast > speed, least, -np.inf)
