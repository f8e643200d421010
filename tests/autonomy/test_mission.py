from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path

import numpy as np
import pytest

from autonomy.config import AppConfig
from autonomy.geo import LocalFrame
from autonomy.mission import Behaviour, MissionPhase, MissionProfile, MissionStateMachine, Place, load_profile
from autonomy.mission.patterns import KeepOut, lawnmower, route_around
from autonomy.mission.profile import SearchConfig, SearchPattern
from autonomy.standoff import SafetyGovernor
from autonomy.types import GeoTrack, SetpointKind, VehicleState
from perception.configuration import ConfigError

REPO = Path(__file__).resolve().parents[2]
MISSIONS = REPO / "configs" / "missions"
HOME = LocalFrame(-0.35, 36.90, 1780.0)


def state_at(
    north: float, east: float, agl: float, time_s: float, armed: bool = True, battery: float = 80.0, vel=(0.0, 0.0, 0.0)
) -> VehicleState:
    lat, lon, alt = HOME.to_geodetic(north, east, -agl)
    return VehicleState(time_s, lat, lon, alt, agl, vel, 0.0, 0.0, 0.0, battery_pct=battery, armed=armed)


def angle_gap(a: float, b: float) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


def herd_at(north: float, east: float, n: int = 3, time_s: float = 0.0, confident: bool = True) -> list[GeoTrack]:
    tracks = []
    for k in range(n):
        lat, lon, alt = HOME.to_geodetic(north + 5.0 * k, east, 0.0)
        tracks.append(GeoTrack(k, "zebra", confident, lat, lon, alt, 2.0, 0.0, 0.0, 0.0, time_s))
    return tracks


@pytest.mark.parametrize(
    "name, behaviour",
    [
        ("observe", Behaviour.OBSERVE),
        ("follow_herd", Behaviour.FOLLOW),
        ("orbit", Behaviour.ORBIT),
        ("survey_then_observe", Behaviour.OBSERVE),
    ],
)
def test_shipped_profiles_load(name, behaviour):
    profile = load_profile(MISSIONS / f"{name}.yaml")
    assert profile.name == name and profile.behaviour is behaviour
    assert len(profile.geofence_lat_lon(HOME)) >= 3


def test_profile_errors_name_file_and_key(tmp_path: Path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("behaviour: observe\nobserve:\n  standoff_m: 50\n")
    with pytest.raises(ConfigError) as err:
        load_profile(bad)
    assert f"{bad}: observe.standoff_m:" in str(err.value)
    typo = tmp_path / "typo.yaml"
    typo.write_text("orbit:\n  radius: 200\n")
    with pytest.raises(ConfigError, match=r"orbit\.radius: unknown key"):
        load_profile(typo)


def test_place_takes_exactly_one_coordinate_pair():
    with pytest.raises(ValueError):
        Place(north_m=1.0, east_m=2.0, lat_deg=0.0, lon_deg=0.0)
    with pytest.raises(ValueError):
        Place(north_m=1.0)
    lat, lon = Place(lat_deg=-0.34, lon_deg=36.91).lat_lon(HOME)
    assert (lat, lon) == (-0.34, 36.91)


def test_lawnmower_sweeps_the_rectangle_leg_by_leg():
    search = SearchConfig(pattern=SearchPattern.LAWNMOWER, width_m=400.0, length_m=600.0, spacing_m=100.0)
    points = lawnmower(np.array([1000.0, 0.0]), search)
    assert len(points) == 10  # five legs, two ends each
    assert points[0] == pytest.approx([700.0, -200.0]) and points[1] == pytest.approx([1300.0, -200.0])
    assert points[2] == pytest.approx([1300.0, -100.0]) and points[-1] == pytest.approx([1300.0, 200.0])


def profile(**changes) -> MissionProfile:
    base = MissionProfile(
        behaviour=Behaviour.OBSERVE,
        transit={"waypoints": [{"north_m": 200.0, "east_m": 0.0}]},
        search={"centre": {"north_m": 200.0, "east_m": 0.0}, "timeout_s": 100.0},
        observe={"standoff_m": 150.0, "altitude_agl_m": 80.0, "duration_s": 60.0},
    )
    return base.model_copy(update=changes)


def test_full_sequence_of_phases_each_with_an_event():
    machine = MissionStateMachine(profile(), HOME)
    step = machine.step(state_at(0, 0, 0, 0.0, armed=False), [])
    assert step.phase is MissionPhase.PREFLIGHT and step.setpoint is None and step.events == ()

    step = machine.step(state_at(0, 0, 0, 1.0), [])
    assert step.phase is MissionPhase.TAKEOFF
    assert step.setpoint.kind is SetpointKind.POSITION_NED and step.setpoint.down == -70.0
    assert [(e.from_phase, e.to_phase) for e in step.events] == [(MissionPhase.PREFLIGHT, MissionPhase.TAKEOFF)]

    step = machine.step(state_at(0, 0, 69.0, 20.0), [])
    assert step.phase is MissionPhase.TRANSIT
    assert (step.setpoint.north, step.setpoint.east) == pytest.approx((200.0, 0.0))

    step = machine.step(state_at(195.0, 0, 80.0, 60.0), [])
    assert step.phase is MissionPhase.SEARCH and step.events[0].reason == "reached the search area"

    step = machine.step(state_at(200.0, 0, 100.0, 70.0), herd_at(500.0, 0.0, time_s=70.0))
    assert step.phase is MissionPhase.OBSERVE
    # The station is 150 m from the herd centroid (505, 0) on the vehicle's side, looking at it.
    assert (step.setpoint.north, step.setpoint.east) == pytest.approx((355.0, 0.0), abs=0.05)
    assert step.setpoint.down == -80.0 and angle_gap(step.setpoint.yaw_deg, 0.0) < 0.01

    step = machine.step(state_at(355.0, 0, 80.0, 131.0), herd_at(500.0, 0.0, time_s=131.0))
    assert step.phase is MissionPhase.RTL
    assert "observation complete" in step.events[0].reason
    # The return is the mission's own, governed like any phase: first a climb where it began.
    assert step.setpoint.kind is SetpointKind.POSITION_NED and step.setpoint.down == -100.0
    assert (step.setpoint.north, step.setpoint.east) == pytest.approx((355.0, 0.0), abs=1e-6)

    step = machine.step(state_at(355.0, 0, 99.0, 150.0), [])
    assert step.phase is MissionPhase.RTL and step.setpoint.north < 1.0 and step.setpoint.down == -100.0

    step = machine.step(state_at(1.0, 0.5, 100.0, 200.0), [])
    assert step.phase is MissionPhase.LAND and step.setpoint is None
    assert step.events[0].reason == "above home, autopilot lands"
    assert all(len(e.statustext) <= 50 for e in step.events)


def airborne_in_search(machine: MissionStateMachine) -> float:
    machine.step(state_at(0, 0, 0, 0.0), [])
    machine.step(state_at(0, 0, 70.0, 10.0), [])
    machine.step(state_at(200.0, 0, 80.0, 20.0), [])
    assert machine.phase is MissionPhase.SEARCH
    return 20.0


def test_battery_below_reserve_returns_home():
    machine = MissionStateMachine(profile(battery_reserve_pct=30.0), HOME)
    t = airborne_in_search(machine)
    assert machine.step(state_at(200.0, 0, 100.0, t + 1, battery=31.0), []).phase is MissionPhase.SEARCH
    step = machine.step(state_at(200.0, 0, 100.0, t + 2, battery=29.0), [])
    assert step.phase is MissionPhase.RTL and step.events[0].reason.startswith("battery 29%")
    assert step.setpoint.north < 1.0 and abs(step.setpoint.east) < 1e-6, "already at the return height: home"


def test_search_times_out_into_rtl():
    machine = MissionStateMachine(profile(), HOME)
    t = airborne_in_search(machine)
    assert machine.step(state_at(200.0, 0, 100.0, t + 99.0), []).phase is MissionPhase.SEARCH
    assert machine.step(state_at(200.0, 0, 100.0, t + 101.0), []).events[0].reason == "search timed out"


def test_spurious_tracks_do_not_count_as_a_herd_and_a_lost_herd_is_searched_for():
    machine = MissionStateMachine(profile(lost_herd_timeout_s=10.0), HOME)
    t = airborne_in_search(machine)
    assert machine.step(state_at(200, 0, 100, t + 1), herd_at(400, 0, confident=False)).phase is MissionPhase.SEARCH
    assert machine.step(state_at(200, 0, 100, t + 2), herd_at(400, 0)).phase is MissionPhase.OBSERVE
    assert machine.step(state_at(250, 0, 80, t + 11), []).phase is MissionPhase.OBSERVE
    step = machine.step(state_at(250, 0, 80, t + 13), [])
    assert step.phase is MissionPhase.SEARCH and step.events[0].reason == "herd lost"


def test_orbit_flies_clockwise_along_the_circle():
    machine = MissionStateMachine(profile(behaviour=Behaviour.ORBIT), HOME)
    t = airborne_in_search(machine)
    # The vehicle is due north of the herd on the orbit radius: clockwise means heading east.
    herd = herd_at(40.0, 0.0, n=1)
    step = machine.step(state_at(200.0, 0, 90.0, t + 1), herd)
    assert step.phase is MissionPhase.ORBIT and step.setpoint.kind is SetpointKind.VELOCITY_NED
    assert step.setpoint.east == pytest.approx(2.0, abs=1e-6)
    assert step.setpoint.north == pytest.approx(0.0, abs=1e-6)
    assert angle_gap(step.setpoint.yaw_deg, 180.0) < 0.01


def test_abort_returns_home_once():
    machine = MissionStateMachine(profile(), HOME)
    airborne_in_search(machine)
    event = machine.abort(30.0, "link lost")
    assert event.to_phase is MissionPhase.RTL and event.from_phase is MissionPhase.SEARCH
    assert machine.abort(31.0, "again") is None
    machine.step(state_at(0.5, 0, 100.0, 40.0), [])
    assert machine.phase is MissionPhase.LAND and machine.abort(41.0, "after landing began") is None


def test_abort_on_the_ground_at_home_lands_at_once():
    machine = MissionStateMachine(profile(), HOME)
    machine.abort(0.0, "battery below reserve")
    step = machine.step(state_at(0, 0, 0, 1.0, armed=False), [])
    assert step.phase is MissionPhase.LAND and step.setpoint is None


def fly_point_mass(
    machine: MissionStateMachine,
    governor: SafetyGovernor,
    animals_at,
    seconds: float,
    start=(0.0, 0.0, 0.0),
    t0: float = 0.0,
    clearance_m: float | None = None,
    dt: float = 0.1,
):
    """Mission proposals through the governor into a point-mass vehicle, until LAND or ``seconds``.

    ``animals_at(t, position)`` gives the animals (north, east) at ``t`` and whether each is seen; seen ones
    are tracks, and with ``clearance_m`` also keep-out circles for the return, that far outside the
    governor's own keep-out of each, as the app makes them. Returns the phases entered, the positions flown,
    the closest horizontal approach to any animal while airborne and the governor's actions.
    """
    pos, vel = np.array(start, dtype=float), np.zeros(3)
    phases: list[MissionPhase] = []
    path = [pos.copy()]
    closest = math.inf
    actions: list[str] = []
    for k in range(int(seconds / dt)):
        t = t0 + k * dt
        animals = animals_at(t, pos)
        tracks = [
            dataclasses.replace(herd_at(*ne, n=1, time_s=t)[0], track_id=i)
            for i, (ne, seen) in enumerate(animals)
            if seen
        ]
        keep_outs = (
            []
            if clearance_m is None or not tracks
            else [
                KeepOut(ne[0], ne[1], radius + clearance_m)
                for (ne, _), radius in zip([a for a in animals if a[1]], governor.keep_out_m(tracks, t))
            ]
        )
        state = state_at(pos[0], pos[1], -pos[2], t, vel=tuple(vel))
        step = machine.step(state, tracks, keep_outs=keep_outs)
        phases.extend(event.to_phase for event in step.events)
        if step.phase is MissionPhase.LAND:
            break
        if step.setpoint is None:
            continue
        verdict = governor.filter(step.setpoint, state, tracks)
        actions.append(verdict.action)
        command = verdict.setpoint
        vel = np.array([command.north, command.east, command.down])
        pos = pos + vel * dt
        pos[2] = min(pos[2], 0.0)
        path.append(pos.copy())
        if -pos[2] > 1.0:
            closest = min(closest, min(float(np.hypot(*(np.asarray(ne) - pos[:2]))) for ne, _ in animals))
    return phases, np.array(path), closest, actions


def test_follow_profile_through_the_governor_keeps_its_distance():
    prof = load_profile(MISSIONS / "follow_herd.yaml")
    machine = MissionStateMachine(prof, HOME)
    governor = SafetyGovernor(HOME, geofence=prof.geofence_lat_lon(HOME))

    def herd(t, pos):  # walking east at 1 m/s, seen within 400 m
        ne = np.array([300.0, 100.0 + t])
        return [(ne, float(np.hypot(*(ne - pos[:2]))) < 400.0)]

    phases, path, closest, _ = fly_point_mass(machine, governor, herd, 300.0)
    assert phases == [
        MissionPhase.TAKEOFF,
        MissionPhase.TRANSIT,
        MissionPhase.SEARCH,
        MissionPhase.FOLLOW,
        MissionPhase.RTL,
        MissionPhase.LAND,
    ]
    assert closest >= 100.0
    assert float(np.hypot(*path[-1][:2])) <= 2.0, "the landing is handed over above home"


def test_return_climbs_first_then_flies_around_an_animal_off_the_line_home():
    """A confirmed elephant 30 m off the straight line home: the return goes round it, never within 100 m."""
    machine = MissionStateMachine(profile(), HOME, return_agl_m=100.0)
    t = airborne_in_search(machine)
    machine.abort(t, "test")
    governor = SafetyGovernor(HOME)
    elephant = np.array([150.0, 30.0])
    phases, path, closest, actions = fly_point_mass(
        machine, governor, lambda *_: [(elephant, True)], 300.0, start=(300.0, 0.0, -80.0), t0=t, clearance_m=10.0
    )
    assert phases == [MissionPhase.LAND]
    assert closest >= governor.config.min_distance_m, f"came within {closest:.1f} m of the elephant"
    assert "retreat" not in actions, "the path home ran inside the governor's keep-out"
    climbing = path[-path[:, 2] < 98.0]
    assert np.abs(climbing[:, :2] - [300.0, 0.0]).max() < 1.0, "moved off before climbing to the return height"
    assert float(np.hypot(*path[-1][:2])) <= 2.0 and -path[-1][2] > 95.0


def test_route_around_keeps_every_leg_outside_every_circle():
    elephant = KeepOut(150.0, 30.0, 115.0)
    # Two more circles: one closes the way round the elephant's east side, one lies clear of the route.
    keep_outs = [elephant, KeepOut(150.0, 200.0, 70.0), KeepOut(-40.0, -200.0, 60.0)]
    start, goal = np.array([300.0, 0.0]), np.zeros(2)
    route = route_around(start, goal, keep_outs)
    assert np.allclose(route[-1], goal)
    points = np.vstack([start, *route])
    samples = np.concatenate([np.linspace(a, b, 200) for a, b in zip(points[:-1], points[1:])])
    for k in keep_outs:
        assert np.hypot(*(samples - [k.north_m, k.east_m]).T).min() >= k.radius_m - 1e-6
    length = float(np.sum(np.hypot(*np.diff(points, axis=0).T)))
    # The shortest way is tangent, arc along the elephant's circle (west side), tangent.
    centre = np.array([elephant.north_m, elephant.east_m])
    to_start, to_goal = start - centre, goal - centre
    tangent = [math.sqrt(v @ v - elephant.radius_m**2) for v in (to_start, to_goal)]
    between = math.acos(to_start @ to_goal / math.hypot(*to_start) / math.hypot(*to_goal))
    arc = between - sum(math.acos(elephant.radius_m / math.hypot(*v)) for v in (to_start, to_goal))
    shortest = sum(tangent) + elephant.radius_m * arc
    assert shortest <= length <= 1.02 * shortest, (length, shortest)


def test_route_around_a_herd_of_many_overlapping_tracks_keeps_clear_of_each():
    # A herd's fragmented tracks: hundreds of overlapping circles of different sizes.
    rng = np.random.default_rng(3)
    centres = rng.normal([150.0, 30.0], 30.0, (600, 2))
    keep_outs = [KeepOut(n, e, r) for (n, e), r in zip(centres, rng.uniform(100.0, 160.0, 600))]
    start, goal = np.array([700.0, 0.0]), np.array([-400.0, 0.0])
    started = time.perf_counter()
    route = route_around(start, goal, keep_outs)
    # The return replans every control step (10 Hz by default): a herd must not stall the loop.
    assert time.perf_counter() - started < 0.1
    points = np.vstack([start, *route])
    samples = np.concatenate([np.linspace(a, b, 400) for a, b in zip(points[:-1], points[1:])])
    clearance = min(float(np.hypot(*(samples - [k.north_m, k.east_m]).T).min()) - k.radius_m for k in keep_outs)
    assert clearance >= -1e-6 and np.allclose(route[-1], goal)


def test_route_around_leaves_a_circle_the_start_is_inside():
    route = route_around(np.array([50.0, 0.0]), np.array([300.0, 0.0]), [KeepOut(0.0, 0.0, 100.0)])
    assert np.allclose(route, [[300.0, 0.0]])
    assert route_around(np.array([300.0, 0.0]), np.zeros(2), []) == [pytest.approx(np.zeros(2))]


def test_a_shipped_profile_loads_by_name(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    monkeypatch.chdir(tmp_path)
    for path in MISSIONS.glob("*.yaml"):
        assert load_profile(path.stem) == load_profile(path)


def test_the_default_profile_is_found_from_any_folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    default = AppConfig().app.profile
    expected = load_profile(REPO / default)
    monkeypatch.chdir(tmp_path)
    assert load_profile(default) == expected
    # A file of that name in the working folder is the one loaded.
    own = tmp_path / default
    own.parent.mkdir(parents=True)
    own.write_text((REPO / default).read_text().replace(f"name: {expected.name}", "name: my_own"))
    assert load_profile(default).name == "my_own"
