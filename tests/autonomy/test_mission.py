from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from autonomy.geo import LocalFrame
from autonomy.mission import Behaviour, MissionPhase, MissionProfile, MissionStateMachine, Place, load_profile
from autonomy.mission.patterns import lawnmower
from autonomy.mission.profile import SearchConfig, SearchPattern
from autonomy.standoff import SafetyGovernor
from autonomy.types import GeoTrack, SetpointKind, VehicleState
from perception.configuration import ConfigError

REPO = Path(__file__).resolve().parents[2]
MISSIONS = REPO / "configs" / "missions"
HOME = LocalFrame(-0.35, 36.90, 1780.0)


def state_at(north: float, east: float, agl: float, time_s: float, armed: bool = True,
             battery: float = 80.0, vel=(0.0, 0.0, 0.0)) -> VehicleState:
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


@pytest.mark.parametrize("name, behaviour", [
    ("observe", Behaviour.OBSERVE), ("follow_herd", Behaviour.FOLLOW), ("orbit", Behaviour.ORBIT),
    ("survey_then_observe", Behaviour.OBSERVE),
])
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
    assert step.phase is MissionPhase.RTL and step.setpoint is None
    assert "observation complete" in step.events[0].reason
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
    assert step.phase is MissionPhase.RTL and step.setpoint is None
    assert step.events[0].reason.startswith("battery 29%")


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


def test_follow_profile_through_the_governor_keeps_its_distance():
    """Mission proposals pass through the governor into a point-mass vehicle."""
    prof = load_profile(MISSIONS / "follow_herd.yaml")
    machine = MissionStateMachine(prof, HOME)
    governor = SafetyGovernor(HOME, geofence=prof.geofence_lat_lon(HOME))
    pos, vel = np.zeros(3), np.zeros(3)
    herd = np.array([300.0, 100.0])
    phases: list[MissionPhase] = []
    closest = math.inf
    dt = 0.1
    for k in range(int(150 / dt)):
        t = k * dt
        herd = herd + np.array([0.0, 1.0]) * dt  # walking east at 1 m/s
        tracks = herd_at(*herd, time_s=t) if np.hypot(*(herd - pos[:2])) < 400 else []
        state = state_at(pos[0], pos[1], -pos[2], t, vel=tuple(vel))
        step = machine.step(state, tracks)
        phases.extend(event.to_phase for event in step.events)
        if step.setpoint is None:
            if step.phase is MissionPhase.RTL:
                break
            continue
        command = governor.filter(step.setpoint, state, tracks).setpoint
        vel = np.array([command.north, command.east, command.down])
        pos = pos + vel * dt
        if pos[2] > 0:
            pos[2] = 0.0
        if -pos[2] > 1.0:
            closest = min(closest, float(np.hypot(*(herd - pos[:2]))))
    assert phases == [MissionPhase.TAKEOFF, MissionPhase.TRANSIT, MissionPhase.SEARCH, MissionPhase.FOLLOW,
                    MissionPhase.RTL]
    assert closest >= 100.0
