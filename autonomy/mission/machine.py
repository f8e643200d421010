"""The mission state machine: PREFLIGHT -> TAKEOFF -> TRANSIT -> SEARCH -> OBSERVE/FOLLOW/ORBIT -> RTL -> LAND.

It is pure: each ``step`` takes the vehicle state, the current geo-tracks and
the time, and returns the proposed setpoint (for the SafetyGovernor, never the
vehicle directly) with the transitions it made. Every transition is a
``MissionEvent``; the app logs it and sends its ``statustext`` to the GCS.

RTL is flown by the mission too, so the governor guards it like any other
phase: climb to the return height where the return began, then fly home
along the shortest path around every keep-out circle given (the animals the
app remembers). Only above home does it end in LAND, whose proposal is None:
the app then hands over to the autopilot's landing, which must pass below the
governor's minimum height.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import Sequence

import numpy as np

from autonomy.geo import LocalFrame, bearing_deg
from autonomy.gimbal import herd_target
from autonomy.mission.patterns import KeepOut, lawnmower, orbit_velocity, route_around, station
from autonomy.mission.profile import Behaviour, MissionProfile
from autonomy.types import GeoTrack, Setpoint, SetpointKind, VehicleState

_STATUSTEXT_MAX = 50  # MAVLink STATUSTEXT text length
_TAKEOFF_TOLERANCE_M = 2.0
_ALTITUDE_GAIN = 0.5
_ORBIT_RADIAL_GAIN = 0.1
_HOME_TOLERANCE_M = 2.0  # the return hands over to the autopilot's landing this close above home


class MissionPhase(str, Enum):
    PREFLIGHT = "PREFLIGHT"
    TAKEOFF = "TAKEOFF"
    TRANSIT = "TRANSIT"
    SEARCH = "SEARCH"
    OBSERVE = "OBSERVE"
    FOLLOW = "FOLLOW"
    ORBIT = "ORBIT"
    RTL = "RTL"
    LAND = "LAND"


_BEHAVIOUR_PHASE = {
    Behaviour.OBSERVE: MissionPhase.OBSERVE,
    Behaviour.FOLLOW: MissionPhase.FOLLOW,
    Behaviour.ORBIT: MissionPhase.ORBIT,
}
_AIRBORNE = {
    MissionPhase.TAKEOFF,
    MissionPhase.TRANSIT,
    MissionPhase.SEARCH,
    MissionPhase.OBSERVE,
    MissionPhase.FOLLOW,
    MissionPhase.ORBIT,
}


@dataclass(frozen=True)
class MissionEvent:
    """One phase transition and why it happened."""

    time_s: float
    from_phase: MissionPhase
    to_phase: MissionPhase
    reason: str

    @property
    def statustext(self) -> str:
        """A GCS message that fits one MAVLink STATUSTEXT."""
        return f"WL {self.to_phase.value}: {self.reason}"[:_STATUSTEXT_MAX]


@dataclass(frozen=True)
class MissionStep:
    phase: MissionPhase
    setpoint: Setpoint | None
    events: tuple[MissionEvent, ...]


class MissionStateMachine:
    """Runs one mission profile from the ground to the return home.

    ``return_agl_m`` is the height above home ground the return climbs to
    before it heads home (it never descends to it).
    """

    def __init__(self, profile: MissionProfile, home: LocalFrame, return_agl_m: float = 100.0) -> None:
        self.profile = profile
        self.home = home
        self.return_agl_m = return_agl_m
        self.phase = MissionPhase.PREFLIGHT
        self._events: list[MissionEvent] = []
        self._phase_since_s = 0.0
        self._mission_start_s: float | None = None
        self._waypoints: list[np.ndarray] = []
        self._waypoint_index = 0
        self._herd_seen_s: float | None = None
        self._station: np.ndarray | None = None
        self._station_herd: np.ndarray | None = None
        self._takeoff_ne = np.zeros(2)
        self._keep_outs: Sequence[KeepOut] = ()
        self._return_from: np.ndarray | None = None
        self._return_agl = return_agl_m
        self._climbed = False

    def abort(self, time_s: float, reason: str) -> MissionEvent | None:
        """Return home now (for failsafes decided outside the mission)."""
        if self.phase in (MissionPhase.RTL, MissionPhase.LAND):
            return None
        self._transition(MissionPhase.RTL, time_s, reason)
        return self._events.pop()

    def step(
        self,
        state: VehicleState,
        tracks: Sequence[GeoTrack],
        time_s: float | None = None,
        keep_outs: Sequence[KeepOut] = (),
    ) -> MissionStep:
        """``keep_outs``: circles the return home flies around (the other phases leave them to the governor)."""
        now = state.time_s if time_s is None else time_s
        self._events = []
        self._keep_outs = keep_outs
        position = self.home.to_ned(state.lat_deg, state.lon_deg, state.alt_amsl_m)
        herd = self._herd(tracks, now)
        self._check_limits(state, now)
        handler = {
            MissionPhase.PREFLIGHT: self._preflight,
            MissionPhase.TAKEOFF: self._takeoff,
            MissionPhase.TRANSIT: self._transit,
            MissionPhase.SEARCH: self._search,
            MissionPhase.OBSERVE: self._observe,
            MissionPhase.FOLLOW: self._follow,
            MissionPhase.ORBIT: self._orbit,
            MissionPhase.RTL: self._return,
            MissionPhase.LAND: lambda *_: None,
        }
        for _ in MissionPhase:
            before = self.phase
            setpoint = handler[self.phase](state, position, herd, now)
            # A phase that ended during this step hands over to the next one at once.
            if setpoint is not None or self.phase is before:
                break
        return MissionStep(self.phase, setpoint, tuple(self._events))

    def _transition(self, to: MissionPhase, time_s: float, reason: str) -> None:
        self._events.append(MissionEvent(time_s, self.phase, to, reason))
        self.phase = to
        self._phase_since_s = time_s
        self._station = None
        if to is MissionPhase.TRANSIT:
            self._waypoints = [p.north_east(self.home) for p in self.profile.transit.waypoints]
            self._waypoint_index = 0
        elif to is MissionPhase.SEARCH:
            centre = self.profile.search.centre.north_east(self.home)
            self._waypoints = lawnmower(centre, self.profile.search)
            self._waypoint_index = 0
        elif to is MissionPhase.RTL:
            self._return_from = None

    def _herd(self, tracks: Sequence[GeoTrack], now: float) -> np.ndarray | None:
        confident = [t for t in tracks if t.confident]
        if len(confident) < self.profile.search.min_confident_tracks:
            return None
        self._herd_seen_s = now
        lat, lon, alt = herd_target(confident)
        return self.home.to_ned(lat, lon, alt)[:2]

    def _check_limits(self, state: VehicleState, now: float) -> None:
        if self.phase not in _AIRBORNE:
            return
        reserve = self.profile.battery_reserve_pct
        if math.isfinite(state.battery_pct) and state.battery_pct < reserve:
            self._transition(MissionPhase.RTL, now, f"battery {state.battery_pct:.0f}% < reserve {reserve:.0f}%")
        elif self._mission_start_s is not None and now - self._mission_start_s > self.profile.max_duration_s:
            self._transition(MissionPhase.RTL, now, "mission time limit")

    def _position_setpoint(self, now: float, ne: np.ndarray, agl_m: float, yaw_deg: float) -> Setpoint:
        return Setpoint(now, SetpointKind.POSITION_NED, float(ne[0]), float(ne[1]), -agl_m, yaw_deg)

    def _preflight(self, state: VehicleState, position: np.ndarray, herd, now: float) -> None:
        reserve = self.profile.battery_reserve_pct
        battery_ok = not math.isfinite(state.battery_pct) or state.battery_pct >= reserve
        if state.armed and state.valid and battery_ok:
            self._mission_start_s = now
            self._takeoff_ne = position[:2].copy()
            self._transition(MissionPhase.TAKEOFF, now, f"armed, climbing to {self.profile.takeoff_alt_m:.0f} m")
        return None

    def _takeoff(self, state: VehicleState, position: np.ndarray, herd, now: float) -> Setpoint | None:
        if state.alt_rel_m >= self.profile.takeoff_alt_m - _TAKEOFF_TOLERANCE_M:
            self._transition(MissionPhase.TRANSIT, now, f"takeoff complete at {state.alt_rel_m:.0f} m")
            return None
        return self._position_setpoint(now, self._takeoff_ne, self.profile.takeoff_alt_m, state.yaw_deg)

    def _follow_waypoints(self, position: np.ndarray, agl_m: float, now: float, yaw_deg: float) -> Setpoint | None:
        radius = self.profile.transit.acceptance_radius_m
        while self._waypoint_index < len(self._waypoints):
            target = self._waypoints[self._waypoint_index]
            offset = target - position[:2]
            if float(np.hypot(*offset)) > radius:
                return self._position_setpoint(now, target, agl_m, bearing_deg(*offset))
            self._waypoint_index += 1
        return None

    def _transit(self, state: VehicleState, position: np.ndarray, herd, now: float) -> Setpoint | None:
        setpoint = self._follow_waypoints(position, self.profile.transit.altitude_agl_m, now, state.yaw_deg)
        if setpoint is None:
            self._transition(MissionPhase.SEARCH, now, "reached the search area")
        return setpoint

    def _search(self, state: VehicleState, position: np.ndarray, herd, now: float) -> Setpoint | None:
        search = self.profile.search
        if herd is not None:
            behaviour = _BEHAVIOUR_PHASE[self.profile.behaviour]
            distance = float(np.hypot(*(herd - position[:2])))
            self._transition(behaviour, now, f"herd found {distance:.0f} m away")
            return None
        if now - self._phase_since_s > search.timeout_s:
            self._transition(MissionPhase.RTL, now, "search timed out")
            return None
        setpoint = self._follow_waypoints(position, search.altitude_agl_m, now, state.yaw_deg)
        if setpoint is None:
            self._waypoint_index = 0
            setpoint = self._follow_waypoints(position, search.altitude_agl_m, now, state.yaw_deg)
        if setpoint is None:
            setpoint = self._position_setpoint(now, self._waypoints[0], search.altitude_agl_m, state.yaw_deg)
        return setpoint

    def _behaviour_over(self, herd, now: float, duration_s: float, what: str) -> bool:
        if now - self._phase_since_s >= duration_s:
            self._transition(MissionPhase.RTL, now, f"{what} complete after {duration_s:.0f} s")
            return True
        if herd is None and (self._herd_seen_s is None or now - self._herd_seen_s > self.profile.lost_herd_timeout_s):
            self._transition(MissionPhase.SEARCH, now, "herd lost")
            return True
        return False

    def _observe(self, state: VehicleState, position: np.ndarray, herd, now: float) -> Setpoint | None:
        cfg = self.profile.observe
        if self._behaviour_over(herd, now, cfg.duration_s, "observation"):
            return None
        if herd is not None and (
            self._station is None or float(np.hypot(*(herd - self._station_herd))) > cfg.restation_m
        ):
            self._station = station(herd, position[:2], cfg.standoff_m)
            self._station_herd = herd
        if self._station is None:
            return self._position_setpoint(now, position[:2], cfg.altitude_agl_m, state.yaw_deg)
        look = self._station_herd - self._station
        return self._position_setpoint(now, self._station, cfg.altitude_agl_m, bearing_deg(*look))

    def _follow(self, state: VehicleState, position: np.ndarray, herd, now: float) -> Setpoint | None:
        cfg = self.profile.follow
        if self._behaviour_over(herd, now, cfg.duration_s, "follow"):
            return None
        if herd is None:
            return self._position_setpoint(now, position[:2], cfg.altitude_agl_m, state.yaw_deg)
        self._station_herd = herd
        target = station(herd, position[:2], cfg.standoff_m)
        return self._position_setpoint(now, target, cfg.altitude_agl_m, bearing_deg(*(herd - target)))

    def _orbit(self, state: VehicleState, position: np.ndarray, herd, now: float) -> Setpoint | None:
        cfg = self.profile.orbit
        if self._behaviour_over(herd, now, cfg.duration_s, "orbit"):
            return None
        if herd is not None:
            self._station_herd = herd
        if self._station_herd is None:
            return self._position_setpoint(now, position[:2], cfg.altitude_agl_m, state.yaw_deg)
        centre = self._station_herd
        velocity = orbit_velocity(centre, position[:2], cfg.radius_m, cfg.speed_mps, cfg.clockwise, _ORBIT_RADIAL_GAIN)
        down_speed = _ALTITUDE_GAIN * (-cfg.altitude_agl_m - position[2])
        yaw = bearing_deg(*(centre - position[:2]))
        return Setpoint(now, SetpointKind.VELOCITY_NED, float(velocity[0]), float(velocity[1]), float(down_speed), yaw)

    def _return(self, state: VehicleState, position: np.ndarray, herd, now: float) -> Setpoint | None:
        if self._return_from is None:
            self._return_from = position[:2].copy()
            self._return_agl = max(self.return_agl_m, state.alt_rel_m)
            self._climbed = False
        if float(np.hypot(*position[:2])) <= _HOME_TOLERANCE_M:
            self._transition(MissionPhase.LAND, now, "above home, autopilot lands")
            return None
        if not self._climbed:
            if state.alt_rel_m < self._return_agl - _TAKEOFF_TOLERANCE_M:
                return self._position_setpoint(now, self._return_from, self._return_agl, state.yaw_deg)
            self._climbed = True
        route = route_around(position[:2], np.zeros(2), self._keep_outs)
        legs = np.diff(np.vstack([position[:2], *route]), axis=0)
        heading = legs[0] / max(float(np.hypot(*legs[0])), 1e-9)
        # Aim along the first leg as far as the whole way home: the vehicle keeps its speed
        # through the path's corners and slows only as it nears home.
        remaining = float(np.sum(np.hypot(legs[:, 0], legs[:, 1])))
        return self._position_setpoint(now, position[:2] + remaining * heading, self._return_agl, bearing_deg(*heading))
