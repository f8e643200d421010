"""The mission profile schema: what to fly, where, and when to come home.

Places are given either in metres north/east of the home (takeoff) position,
which keeps a profile usable anywhere, or as absolute latitude/longitude.
"""

from __future__ import annotations

from enum import Enum
from pathlib import Path

import numpy as np
from pydantic import Field, model_validator

from autonomy.geo import LocalFrame
from configs import locate
from perception.configuration import StrictModel, load_yaml


class Place(StrictModel):
    north_m: float | None = Field(None, ge=-50000.0, le=50000.0, description="metres north of home")
    east_m: float | None = Field(None, ge=-50000.0, le=50000.0, description="metres east of home")
    lat_deg: float | None = Field(None, ge=-90.0, le=90.0, description="latitude in degrees")
    lon_deg: float | None = Field(None, ge=-180.0, le=180.0, description="longitude in degrees")

    @model_validator(mode="after")
    def _one_pair(self) -> "Place":
        local = self.north_m is not None and self.east_m is not None
        geodetic = self.lat_deg is not None and self.lon_deg is not None
        given = [v is not None for v in (self.north_m, self.east_m, self.lat_deg, self.lon_deg)]
        if local == geodetic or sum(given) != 2:
            raise ValueError("give either north_m and east_m, or lat_deg and lon_deg")
        return self

    def north_east(self, home: LocalFrame) -> np.ndarray:
        if self.north_m is not None:
            return np.array([self.north_m, self.east_m])
        return home.to_ned(self.lat_deg, self.lon_deg, home.alt_amsl_m)[:2]

    def lat_lon(self, home: LocalFrame) -> tuple[float, float]:
        if self.lat_deg is not None:
            return self.lat_deg, self.lon_deg
        lat, lon, _ = home.to_geodetic(self.north_m, self.east_m, 0.0)
        return lat, lon


class Behaviour(str, Enum):
    OBSERVE = "observe"
    FOLLOW = "follow"
    ORBIT = "orbit"


class SearchPattern(str, Enum):
    LOITER = "loiter"
    LAWNMOWER = "lawnmower"


class TransitConfig(StrictModel):
    waypoints: tuple[Place, ...] = Field((), description="places flown through on the way to the search area")
    altitude_agl_m: float = Field(80.0, ge=60.0, le=120.0, description="transit height above home ground")
    acceptance_radius_m: float = Field(10.0, gt=0.0, le=200.0, description="a waypoint counts as reached within this")


class SearchConfig(StrictModel):
    pattern: SearchPattern = Field(SearchPattern.LOITER, description="loiter at the centre, or sweep a rectangle")
    centre: Place = Field(default_factory=lambda: Place(north_m=0.0, east_m=0.0), description="search area centre")
    width_m: float = Field(400.0, gt=0.0, le=10000.0, description="lawnmower: extent across the legs")
    length_m: float = Field(600.0, gt=0.0, le=10000.0, description="lawnmower: length of each leg")
    spacing_m: float = Field(100.0, gt=0.0, le=2000.0, description="lawnmower: distance between legs")
    heading_deg: float = Field(0.0, ge=0.0, lt=360.0, description="lawnmower: direction of the legs")
    altitude_agl_m: float = Field(100.0, ge=60.0, le=120.0, description="search height above home ground")
    timeout_s: float = Field(300.0, gt=0.0, le=7200.0, description="give up and return after this long")
    min_confident_tracks: int = Field(1, ge=1, le=1000, description="confident tracks that count as a herd")


class ObserveConfig(StrictModel):
    standoff_m: float = Field(150.0, ge=100.0, le=2000.0, description="horizontal distance kept from the herd")
    altitude_agl_m: float = Field(80.0, ge=60.0, le=120.0, description="observation height above home ground")
    duration_s: float = Field(120.0, gt=0.0, le=7200.0, description="how long to observe before returning")
    restation_m: float = Field(40.0, gt=0.0, le=1000.0, description="move the station when the herd has moved this far")


class FollowConfig(StrictModel):
    standoff_m: float = Field(150.0, ge=100.0, le=2000.0, description="horizontal distance kept from the herd")
    altitude_agl_m: float = Field(80.0, ge=60.0, le=120.0, description="following height above home ground")
    duration_s: float = Field(120.0, gt=0.0, le=7200.0, description="how long to follow before returning")


class OrbitConfig(StrictModel):
    radius_m: float = Field(160.0, ge=100.0, le=2000.0, description="orbit radius around the herd")
    altitude_agl_m: float = Field(90.0, ge=60.0, le=120.0, description="orbit height above home ground")
    speed_mps: float = Field(2.0, gt=0.0, le=15.0, description="speed along the orbit")
    clockwise: bool = Field(True, description="direction seen from above")
    duration_s: float = Field(120.0, gt=0.0, le=7200.0, description="how long to orbit before returning")


def _default_geofence() -> tuple[Place, ...]:
    return tuple(Place(north_m=n, east_m=e) for n, e in ((-1000, -1000), (-1000, 1000), (1000, 1000), (1000, -1000)))


class MissionProfile(StrictModel):
    name: str = Field("observe", min_length=1, max_length=64, description="profile name")
    behaviour: Behaviour = Field(Behaviour.OBSERVE, description="what to do once a herd is found")
    takeoff_alt_m: float = Field(70.0, ge=60.0, le=120.0, description="takeoff height above home ground")
    transit: TransitConfig = Field(default_factory=TransitConfig, description="flight to the search area")
    search: SearchConfig = Field(default_factory=SearchConfig, description="how to look for a herd")
    observe: ObserveConfig = Field(default_factory=ObserveConfig, description="observe: hold a station")
    follow: FollowConfig = Field(default_factory=FollowConfig, description="follow: keep station on a moving herd")
    orbit: OrbitConfig = Field(default_factory=OrbitConfig, description="orbit: circle the herd")
    battery_reserve_pct: float = Field(25.0, ge=5.0, le=90.0, description="return home below this battery level")
    lost_herd_timeout_s: float = Field(
        20.0, gt=0.0, le=600.0, description="search again after losing the herd this long"
    )
    max_duration_s: float = Field(1200.0, gt=0.0, le=14400.0, description="return home after this mission time")
    geofence: tuple[Place, ...] = Field(
        default_factory=_default_geofence, min_length=3, description="polygon the vehicle must stay inside"
    )

    def geofence_lat_lon(self, home: LocalFrame) -> list[tuple[float, float]]:
        """The geofence as (lat, lon) vertices, as the SafetyGovernor takes it."""
        return [place.lat_lon(home) for place in self.geofence]

    def uses_lat_lon(self) -> bool:
        """Whether any place is given in latitude/longitude, so that where it lies depends on the home position."""
        places = (*self.transit.waypoints, self.search.centre, *self.geofence)
        return any(place.lat_deg is not None for place in places)

    def herd_distance(self) -> tuple[str, float]:
        """The key and value of the horizontal distance the selected behaviour keeps from the herd."""
        if self.behaviour is Behaviour.ORBIT:
            return "orbit.radius_m", self.orbit.radius_m
        section = self.behaviour.value
        return f"{section}.standoff_m", getattr(self, section).standoff_m

    def flown_altitudes(self) -> tuple[tuple[str, float], ...]:
        """(key, metres above home ground) of every height the mission holds, its selected behaviour's included."""
        section = self.behaviour.value
        return (
            ("takeoff_alt_m", self.takeoff_alt_m),
            ("transit.altitude_agl_m", self.transit.altitude_agl_m),
            ("search.altitude_agl_m", self.search.altitude_agl_m),
            (f"{section}.altitude_agl_m", getattr(self, section).altitude_agl_m),
        )


def load_profile(profile: Path | str) -> MissionProfile:
    """Load a mission profile file, or the shipped profile of a name; errors name the file and the key."""
    return load_yaml(locate(profile, "missions"), MissionProfile)
