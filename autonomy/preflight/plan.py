"""The mission-plan check: does the profile ask only for what the SafetyGovernor lets the vehicle fly?

The governor keeps the vehicle ``standoff.margin_m`` inside the geofence, ``min_distance_m + margin_m``
from animals and between ``min_agl_m + margin_m`` and ``max_agl_m - margin_m`` above ground. A profile
asking for less loads fine but cannot be flown: the vehicle stalls at the fence or the floor mid-mission.

Places are checked in the home NED frame: home itself, each transit waypoint, the legs from home through
the waypoints to the search area, the search path (the loiter centre, or every lawnmower leg), and the
ring the behaviour flies around a herd found anywhere on that search path (orbit radius, or the observe
or follow standoff), which must clear the fence by its radius plus the margin.
"""

from __future__ import annotations

import math

import numpy as np

from autonomy.geo import LocalFrame
from autonomy.mission.patterns import lawnmower
from autonomy.mission.profile import MissionProfile
from autonomy.preflight.result import CheckResult
from autonomy.standoff import SafetyGovernor, StandoffConfig, point_in_polygon

# Where home is does not matter to places given in metres from it.
_ANY_HOME = LocalFrame(0.0, 0.0, 0.0)


def check_plan(profile: MissionProfile, standoff: StandoffConfig, home: LocalFrame | None) -> CheckResult:
    """FAIL naming every place, altitude or distance of ``profile`` that contradicts the fence or ``standoff``.

    ``home`` is the vehicle's home position; without it only profiles whose places are all north/east of home
    can be checked.
    """
    if home is None and profile.uses_lat_lon():
        return CheckResult.failed(
            "plan",
            "the profile places things by lat/lon, and the vehicle reported no home "
            "position to check them against the geofence",
        )
    frame = home or _ANY_HOME
    try:
        fence = SafetyGovernor(frame, standoff, profile.geofence_lat_lon(frame)).fence_ne
    except ValueError as exc:
        return CheckResult.failed("plan", f"geofence: {exc}")
    problems = _fence_problems(profile, standoff, frame, fence) + _limit_problems(profile, standoff)
    if problems:
        return CheckResult.failed("plan", "; ".join(problems))
    key, distance = profile.herd_distance()
    heights = [value for _, value in profile.flown_altitudes()]
    return CheckResult.passed(
        "plan",
        f"{profile.name}: home, {len(profile.transit.waypoints)} waypoint(s), the {profile.search.pattern.value} "
        f"search and a {distance:g} m {profile.behaviour.value} ring around it inside the geofence; "
        f"heights {min(heights):g}-{max(heights):g} m AGL; {key} {distance:g} m",
    )


def _fence_problems(
    profile: MissionProfile, standoff: StandoffConfig, frame: LocalFrame, fence: np.ndarray
) -> list[str]:
    margin = standoff.margin_m
    stops = [("home", np.zeros(2))]
    stops += [(f"transit waypoint {i}", p.north_east(frame)) for i, p in enumerate(profile.transit.waypoints, 1)]
    problems = []
    inside = []
    for name, point in stops:
        problem = _outside(f"{name} ({point[0]:.0f} m N, {point[1]:.0f} m E)", np.array([point]), fence, margin)
        problems += [problem] if problem else []
        inside.append(problem is None)
    path = np.array(lawnmower(profile.search.centre.north_east(frame), profile.search))
    search_problem = _outside(f"the {profile.search.pattern.value} search area", path, fence, margin)
    inside.append(search_problem is None)
    stops.append(("the search area", path[0]))
    for k, ((start, a), (end, b)) in enumerate(zip(stops[:-1], stops[1:])):
        if inside[k] and inside[k + 1]:  # a leg to a place already outside says nothing new
            problem = _outside(f"the leg from {start} to {end}", np.array([a, b]), fence, margin)
            problems += [problem] if problem else []
    if search_problem:
        return problems + [search_problem]
    key, distance = profile.herd_distance()
    gap = _clearance(path, fence)
    if gap < distance + margin:
        problems.append(
            f"a herd in the search area puts the {profile.behaviour.value} ({key} {distance:g} m) outside "
            f"the geofence: the search area is only {gap:.0f} m inside it, "
            f"{distance + margin:g} m needed (standoff.margin_m {margin:g} m included)"
        )
    return problems


def _limit_problems(profile: MissionProfile, standoff: StandoffConfig) -> list[str]:
    floor = standoff.min_agl_m + standoff.margin_m
    ceiling = standoff.max_agl_m - standoff.margin_m
    problems = []
    for key, height in profile.flown_altitudes():
        if height < floor:
            problems.append(
                f"{key} {height:g} m is below the governor's floor {floor:g} m "
                f"(standoff.min_agl_m {standoff.min_agl_m:g} + margin_m {standoff.margin_m:g})"
            )
        elif height > ceiling:
            problems.append(
                f"{key} {height:g} m is above the governor's ceiling {ceiling:g} m "
                f"(standoff.max_agl_m {standoff.max_agl_m:g} - margin_m {standoff.margin_m:g})"
            )
    key, distance = profile.herd_distance()
    closest = standoff.min_distance_m + standoff.margin_m
    if distance < closest:
        problems.append(
            f"{key} {distance:g} m is closer than the governor lets the vehicle go, {closest:g} m "
            f"(standoff.min_distance_m {standoff.min_distance_m:g} + margin_m {standoff.margin_m:g})"
        )
    return problems


def _outside(name: str, path: np.ndarray, fence: np.ndarray, margin_m: float) -> str | None:
    """Why the point or polyline ``path`` is not ``margin_m`` inside the fence, or None when it is."""
    gap = _clearance(path, fence)
    if gap is None:
        return f"{name} is outside the geofence" if len(path) == 1 else f"{name} leaves the geofence"
    if gap < margin_m:
        return f"{name} is {gap:.1f} m from the geofence edge, closer than standoff.margin_m {margin_m:g} m"
    return None


def _clearance(path: np.ndarray, fence: np.ndarray) -> float | None:
    """The least distance from the polyline ``path`` (one point or more) to the fence's edges; None when it leaves."""
    if not all(point_in_polygon(point, fence) for point in path):
        return None
    segments = zip(path[:-1], path[1:]) if len(path) > 1 else [(path[0], path[0])]
    edges = list(zip(fence, np.roll(fence, -1, axis=0)))
    best = math.inf
    for a, b in segments:
        for c, d in edges:
            if _cross(b - a, c - a) * _cross(b - a, d - a) < 0 and _cross(d - c, a - c) * _cross(d - c, b - c) < 0:
                return None
            best = min(
                best,
                _point_to_segment(a, c, d),
                _point_to_segment(b, c, d),
                _point_to_segment(c, a, b),
                _point_to_segment(d, a, b),
            )
    return best


def _cross(u: np.ndarray, v: np.ndarray) -> float:
    return float(u[0] * v[1] - u[1] * v[0])


def _point_to_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    length2 = float(ab @ ab)
    t = 0.0 if length2 == 0.0 else min(max(float((p - a) @ ab) / length2, 0.0), 1.0)
    return float(np.hypot(*(p - a - t * ab)))
