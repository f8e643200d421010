"""The mission-plan check: a profile that asks for what the SafetyGovernor will not fly FAILs preflight."""

from __future__ import annotations

import pytest
import yaml

from autonomy.cli import main
from autonomy.cli.errors import ExitCode
from autonomy.geo import LocalFrame
from autonomy.mission.profile import MissionProfile, load_profile
from autonomy.preflight import CheckStatus
from autonomy.preflight.plan import check_plan
from autonomy.preflight.runner import run_preflight
from autonomy.standoff import StandoffConfig
from tests.autonomy.test_preflight import vehicle_port, write_config  # noqa: F401  (the fixture)
from tests.helpers import REPO

SIM_HOME = LocalFrame(0.02, 36.90, 1780.0)  # where the simulated vehicle's home is (sim.vehicle DEFAULT_HOME)


def square_fence(half_m: float, north_m: float = 0.0, east_m: float = 0.0) -> list[dict]:
    return [
        {"north_m": north_m + n, "east_m": east_m + e}
        for n, e in ((-half_m, -half_m), (half_m, -half_m), (half_m, half_m), (-half_m, half_m))
    ]


def profile(**fields) -> MissionProfile:
    """A loiter-and-observe profile near home inside a 2 km square, with ``fields`` replacing its sections."""
    base = {
        "name": "test",
        "behaviour": "observe",
        "transit": {"waypoints": [{"north_m": 200.0, "east_m": 0.0}]},
        "search": {"pattern": "loiter", "centre": {"north_m": 300.0, "east_m": 0.0}},
        "geofence": square_fence(1000.0),
    }
    return MissionProfile.model_validate({**base, **fields})


def write_profile(folder, plan: MissionProfile) -> str:
    path = folder / "profile.yaml"
    path.write_text(yaml.safe_dump(plan.model_dump(mode="json", exclude_none=True)))
    return str(path)


@pytest.mark.parametrize("path", sorted((REPO / "configs" / "missions").glob("*.yaml")), ids=lambda p: p.stem)
def test_every_shipped_profile_passes_the_plan_check(path):
    result = check_plan(load_profile(path), StandoffConfig(), None)
    assert result.status is CheckStatus.PASS, result.reason


def far_waypoint_profile() -> MissionProfile:
    """The issue's example: a waypoint 5 km out and a 200 m fence; everything else fits."""
    return profile(
        transit={"waypoints": [{"north_m": 5000.0, "east_m": 0.0}]},
        search={"pattern": "loiter", "centre": {"north_m": 0.0, "east_m": 0.0}},
        geofence=square_fence(200.0),
    )


def test_waypoint_5_km_out_of_a_200_m_fence_fails():
    result = check_plan(far_waypoint_profile(), StandoffConfig(), None)
    assert result.status is CheckStatus.FAIL
    assert result.reason == "transit waypoint 1 (5000 m N, 0 m E) is outside the geofence"


def test_home_outside_the_fence_fails():
    # The fence is 2 km north of home: every place inside it, but the take-off is outside.
    plan = profile(
        transit={"waypoints": [{"north_m": 2000.0, "east_m": 0.0}]},
        search={"pattern": "loiter", "centre": {"north_m": 2100.0, "east_m": 0.0}},
        geofence=square_fence(500.0, north_m=2000.0),
    )
    result = check_plan(plan, StandoffConfig(), None)
    assert result.status is CheckStatus.FAIL
    assert result.reason.startswith("home (0 m N, 0 m E) is outside the geofence")


def test_home_inside_the_fence_edge_margin_fails():
    margin = StandoffConfig().margin_m
    plan = profile(
        geofence=[
            {"north_m": -margin / 2, "east_m": -1000.0},
            {"north_m": 1000.0, "east_m": -1000.0},
            {"north_m": 1000.0, "east_m": 1000.0},
            {"north_m": -margin / 2, "east_m": 1000.0},
        ]
    )
    result = check_plan(plan, StandoffConfig(), None)
    assert result.status is CheckStatus.FAIL
    assert f"home (0 m N, 0 m E) is {margin / 2:.1f} m from the geofence edge" in result.reason


def test_orbit_around_the_search_area_outside_the_fence_fails():
    # The herd is looked for 100 m inside the fence's north edge; a 160 m orbit around it crosses the fence.
    def orbit_inside_by(gap_m: float) -> MissionProfile:
        return profile(
            behaviour="orbit",
            orbit={"radius_m": 160.0},
            search={"pattern": "loiter", "centre": {"north_m": 1000.0 - gap_m, "east_m": 0.0}},
            transit={"waypoints": []},
            geofence=square_fence(1000.0),
        )

    result = check_plan(orbit_inside_by(100.0), StandoffConfig(), None)
    assert result.status is CheckStatus.FAIL
    assert result.reason == (
        "a herd in the search area puts the orbit (orbit.radius_m 160 m) outside the geofence: "
        "the search area is only 100 m inside it, 165 m needed (standoff.margin_m 5 m included)"
    )
    assert check_plan(orbit_inside_by(166.0), StandoffConfig(), None).status is CheckStatus.PASS


def test_lawnmower_sweep_past_the_fence_fails():
    plan = profile(
        search={
            "pattern": "lawnmower",
            "centre": {"north_m": 600.0, "east_m": 0.0},
            "width_m": 400.0,
            "length_m": 1200.0,
            "spacing_m": 100.0,
        }
    )
    result = check_plan(plan, StandoffConfig(), None)
    assert result.status is CheckStatus.FAIL  # the legs run from 0 to 1200 m north; the fence ends at 1000 m
    assert "the lawnmower search area leaves the geofence" in result.reason


def test_leg_across_a_notch_of_the_fence_fails():
    # A U-shaped fence: the waypoint and the search centre are inside, the straight leg between them is not.
    fence = [
        {"north_m": n, "east_m": e}
        for n, e in (
            (-500, -1000),
            (1000, -1000),
            (1000, -300),
            (100, -300),
            (100, 300),
            (1000, 300),
            (1000, 1000),
            (-500, 1000),
        )
    ]
    plan = profile(
        transit={"waypoints": [{"north_m": 0.0, "east_m": -650.0}]},
        search={"pattern": "loiter", "centre": {"north_m": 600.0, "east_m": 650.0}},
        observe={"standoff_m": 150.0},
        geofence=fence,
    )
    result = check_plan(plan, StandoffConfig(), None)
    assert result.status is CheckStatus.FAIL
    assert result.reason == "the leg from transit waypoint 1 to the search area leaves the geofence"


def test_profile_altitude_below_the_standoff_floor_fails():
    standoff = StandoffConfig(min_agl_m=80.0)
    plan = profile(
        search={"pattern": "loiter", "centre": {"north_m": 300.0, "east_m": 0.0}, "altitude_agl_m": 100.0},
        takeoff_alt_m=90.0,
        transit={"waypoints": [], "altitude_agl_m": 90.0},
        observe={"altitude_agl_m": 70.0},
    )
    result = check_plan(plan, standoff, None)
    assert result.status is CheckStatus.FAIL
    assert result.reason == (
        "observe.altitude_agl_m 70 m is below the governor's floor 85 m (standoff.min_agl_m 80 + margin_m 5)"
    )


def test_profile_altitude_at_min_agl_is_inside_the_governor_margin_and_fails():
    result = check_plan(profile(takeoff_alt_m=60.0), StandoffConfig(), None)
    assert result.status is CheckStatus.FAIL
    assert "takeoff_alt_m 60 m is below the governor's floor 65 m" in result.reason


def test_profile_altitude_above_the_ceiling_fails():
    result = check_plan(profile(transit={"waypoints": [], "altitude_agl_m": 118.0}), StandoffConfig(), None)
    assert result.status is CheckStatus.FAIL
    assert "transit.altitude_agl_m 118 m is above the governor's ceiling 115 m" in result.reason


def test_standoff_closer_than_the_governor_allows_fails():
    standoff = StandoffConfig(min_distance_m=200.0)
    result = check_plan(profile(behaviour="follow", follow={"standoff_m": 140.0}), standoff, None)
    assert result.status is CheckStatus.FAIL
    assert "follow.standoff_m 140 m is closer than the governor lets the vehicle go, 205 m" in result.reason


def test_lat_lon_places_are_checked_against_the_vehicle_home():
    corners = [SIM_HOME.to_geodetic(n, e, 0.0)[:2] for n, e in ((1500, -500), (2500, -500), (2500, 500), (1500, 500))]
    plan = profile(
        geofence=[{"lat_deg": lat, "lon_deg": lon} for lat, lon in corners],
        transit={"waypoints": []},
        search={"pattern": "loiter", "centre": {"north_m": 2000.0, "east_m": 0.0}},
    )
    assert check_plan(plan, StandoffConfig(), None).reason.startswith("the profile places things by lat/lon")
    result = check_plan(plan, StandoffConfig(), SIM_HOME)
    assert result.status is CheckStatus.FAIL
    assert result.reason.startswith("home (0 m N, 0 m E) is outside the geofence")


def test_preflight_and_run_refuse_the_5_km_waypoint_without_force(tmp_path, vehicle_port, capsys):
    port, _ = vehicle_port
    config = write_config(tmp_path, port, app={"profile": write_profile(tmp_path, far_waypoint_profile())})
    report = run_preflight(config)
    assert [r.name for r in report.failures] == ["plan"], report.table()
    assert main(["preflight", "--config", config]) == ExitCode.CHECK_FAILED
    out = capsys.readouterr().out
    assert any(line.startswith("plan") and "FAIL" in line and "5000 m N" in line for line in out.splitlines())
    assert main(["run", "--config", config, "--out", str(tmp_path / "run")]) == ExitCode.CHECK_FAILED
    err = capsys.readouterr().err
    assert "preflight failed: plan; fix it or pass --force" in err


def test_preflight_checks_a_lat_lon_fence_against_the_vehicle_home(tmp_path, vehicle_port):
    port, _ = vehicle_port
    inside = [
        SIM_HOME.to_geodetic(n, e, 0.0)[:2] for n, e in ((-1000, -1000), (1000, -1000), (1000, 1000), (-1000, 1000))
    ]
    away = [
        SIM_HOME.to_geodetic(n + 2500, e, 0.0)[:2]
        for n, e in ((-1000, -1000), (1000, -1000), (1000, 1000), (-1000, 1000))
    ]
    for corners, status in ((inside, CheckStatus.PASS), (away, CheckStatus.FAIL)):
        plan = profile(
            geofence=[{"lat_deg": lat, "lon_deg": lon} for lat, lon in corners],
            transit={"waypoints": []},
            search={"pattern": "loiter", "centre": {"north_m": 0.0, "east_m": 0.0}},
        )
        report = run_preflight(write_config(tmp_path, port, app={"profile": write_profile(tmp_path, plan)}))
        assert report.result("plan").status is status, report.table()
    assert report.result("plan").reason.startswith("home (0 m N, 0 m E) is outside the geofence")
