"""The governor's one-step look-ahead, at the exact boundary where it must give way.

The governor lets the mission fly a velocity only while, after one control
period flying it, an escape would still remain. Each case here finds, with the
escape planner alone, the distance (or fence position) at which that stops
being true for the real control period, and checks the governor on both sides
of it: just inside, it gives the mission's velocity up for an escape; just
outside, it passes it unchanged. The state after the period is worked out here
from the kinematics: at constant velocity the vehicle moves velocity x period,
and each animal's worst-case disc grows by its speed x period.

The scene: one zebra ahead (north), walking away at 2 m/s, and the vehicle
flying at it at 1.5 m/s (under the 1.7 m/s approach limit, so no limit trims
the velocity). The disc grows at the zebra's speed in every direction, so the
vehicle must turn round in time.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from autonomy.escape import EscapePlanner, Threats
from autonomy.plane_geometry import Polygon
from autonomy.standoff import SafetyGovernor, StandoffConfig
from autonomy.types import GeoTrack, Setpoint, SetpointKind, VehicleState
from tests.autonomy.governor_harness import HOME, fence_latlon, ned_to_geodetic

CFG = StandoffConfig()
FLYING_MPS = 1.5
WALKING_MPS = 2.0
ERROR_M = 1.0
CLOSES = "an escape would close"


def _zebra(north_m: float, seen_s: float) -> GeoTrack:
    lat, lon, alt = ned_to_geodetic(np.array([[north_m, 0.0, 0.0]]))
    return GeoTrack(
        1, "zebra", True, float(lat[0]), float(lon[0]), float(alt[0]), ERROR_M, WALKING_MPS, 0.0, seen_s, seen_s
    )


def _state(time_s: float) -> VehicleState:
    return VehicleState(
        time_s, HOME.lat_deg, HOME.lon_deg, HOME.alt_amsl_m + 80.0, 80.0, (FLYING_MPS, 0.0, 0.0), 0.0, 0.0, 0.0
    )


def _proposal(time_s: float) -> Setpoint:
    return Setpoint(time_s, SetpointKind.VELOCITY_NED, FLYING_MPS, 0.0, 0.0, 0.0)


def _verdict(zebra_north_m: float, period_s: float | None, fence_ne: np.ndarray | None = None):
    """The governor's verdict on flying on, on its first call (``period_s`` None) or one period after a first."""
    governor = SafetyGovernor(HOME, CFG, None if fence_ne is None else fence_latlon(fence_ne))
    now = 0.0
    if period_s is not None:
        governor.filter(_proposal(0.0), _state(0.0), [])
        now = period_s
    return governor.filter(_proposal(now), _state(now), [_zebra(zebra_north_m, now)])


def _escape_after(zebra_north_m: float, period_s: float, fence_ne: np.ndarray | None = None) -> bool:
    """Whether an escape remains after flying on for ``period_s`` (the planner alone is the judge)."""
    fence = None if fence_ne is None else Polygon(fence_ne)
    planner = EscapePlanner(CFG.min_distance_m, CFG.cruise_speed_mps, CFG.braking_accel_mps2, CFG.margin_m, fence)
    zebra = _zebra(zebra_north_m, 0.0)
    centre = HOME.to_ned_many([zebra.lat_deg], [zebra.lon_deg], [zebra.alt_amsl_m])[:, :2]
    approach = CFG.max_approach_speed_mps - CFG.speed_margin_mps  # the zebra walks away: its zone limit is this
    grown = Threats(centre, np.array([ERROR_M + WALKING_MPS * period_s]), np.array([WALKING_MPS]), np.array([approach]))
    velocity = np.array([FLYING_MPS, 0.0])
    gap_now = math.inf if fence is None else float(fence.signed_gap(np.zeros((1, 2)))[0])
    return planner.viable(velocity * period_s, velocity, grown, gap_now, 0.0)


def _boundary(viable, low: float, high: float) -> float:
    """Where ``viable`` turns from False (at ``low``) to True (at ``high``)."""
    assert not viable(low) and viable(high)
    for _ in range(40):
        middle = 0.5 * (low + high)
        low, high = (low, middle) if viable(middle) else (middle, high)
    return high


@pytest.mark.parametrize("period_s", [0.25, 0.5])
def test_the_look_ahead_steps_one_real_control_period(period_s):
    edge = _boundary(lambda d: _escape_after(d, period_s), 101.5, 130.0)
    inside, outside = _verdict(edge - 0.25, period_s), _verdict(edge + 0.25, period_s)
    print(
        f"{period_s} s period: escape lost from {edge:.2f} m; {inside.action} at -0.25 m, {outside.action} at +0.25 m"
    )
    assert CLOSES in inside.reasons and inside.action == "retreat"
    assert outside.action == "pass"
    assert (outside.setpoint.north, outside.setpoint.east) == (FLYING_MPS, 0.0)
    # A step of a tenth of a second (the first call's guess) would still allow flying on just inside.
    assert edge - 0.25 > _boundary(lambda d: _escape_after(d, 0.1), 101.5, 130.0)


def test_the_first_call_looks_a_tenth_of_a_second_ahead():
    # Before a second call shows the control period, the look-ahead assumes 0.1 s, not none.
    edge = _boundary(lambda d: _escape_after(d, 0.1), 101.5, 130.0)
    assert edge - 0.1 > _boundary(lambda d: _escape_after(d, 0.0), 101.5, 130.0)
    inside, outside = _verdict(edge - 0.1, None), _verdict(edge + 0.1, None)
    assert CLOSES in inside.reasons and inside.action == "retreat"
    assert outside.action == "pass"


def test_an_escape_may_run_right_up_to_the_fence():
    # A fence 300 m to each side and some tens of metres behind: the way out runs south, and only
    # stays open while it fits inside the fence. Touching the fence is allowed; crossing it is not.
    def fence(south_m: float) -> np.ndarray:
        return np.array([[-south_m, -300.0], [-south_m, 300.0], [500.0, 300.0], [500.0, -300.0]])

    zebra_m = 109.5
    assert _escape_after(zebra_m, 0.5)  # without a fence, flying on is safe
    edge = _boundary(lambda south: _escape_after(zebra_m, 0.5, fence(south)), 30.0, 80.0)
    inside, outside = _verdict(zebra_m, 0.5, fence(edge - 0.5)), _verdict(zebra_m, 0.5, fence(edge + 0.5))
    print(f"escape lost with the fence closer than {edge:.2f} m behind")
    assert CLOSES in inside.reasons and inside.action == "retreat"
    assert outside.action == "pass"
