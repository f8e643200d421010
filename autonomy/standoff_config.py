"""The SafetyGovernor's limits (the ``standoff`` configuration section).

Defaults follow the wildlife-disturbance literature: most species react to
drones below about 60 m above ground and within about 100 m (Bennitt, Bartlam-
Brooks, Hubel & Wilson 2019, "Terrestrial mammalian wildlife responses to
Unmanned Aerial Systems approaches", Scientific Reports 9:2142), and elephant
protocols approach at no more than 2 m/s and at an angle of at most 45 degrees
(Hartmann, Fishlock & Leslie 2021, "First guidelines and suggested best
protocol for surveying African elephants using a drone", Koedoe 63(1)).

Top speeds are the "Speed of Animals" table of Natural History magazine (March
1974, American Museum of Natural History), rounded up to 0.1 m/s: a keep-out
that grows too slowly is the unsafe error, so each is the table's top speed
rather than a typical one.
"""

from __future__ import annotations

from pydantic import Field, model_validator

from perception.configuration import StrictModel


class TopSpeeds(StrictModel):
    zebra: float = Field(17.9, gt=0.0, le=40.0, description="zebra: 40 mph (Natural History 1974)")
    giraffe: float = Field(14.3, gt=0.0, le=40.0, description="giraffe: 32 mph (Natural History 1974)")
    elephant: float = Field(
        11.2,
        gt=0.0,
        le=40.0,
        description="elephant: 25 mph charging (Natural History 1974); Hutchinson et al. 2003 timed at most 6.8 m/s",
    )
    unknown: float = Field(
        22.4,
        gt=0.0,
        le=40.0,
        description="any other species: 50 mph, lion, wildebeest and Thomson's gazelle (Natural History 1974)",
    )

    def of(self, species: str) -> float:
        """Top speed of ``species`` (a detector class name); ``unknown`` for one not listed."""
        name = species.strip().lower()
        return getattr(self, name) if name in ("zebra", "giraffe", "elephant") else self.unknown


class StandoffConfig(StrictModel):
    min_distance_m: float = Field(
        100.0, ge=0.0, le=2000.0, description="minimum horizontal distance to any animal (Bennitt et al. 2019)"
    )
    min_agl_m: float = Field(60.0, ge=0.0, le=500.0, description="minimum height above ground (Bennitt et al. 2019)")
    max_agl_m: float = Field(120.0, gt=0.0, le=500.0, description="maximum height above ground")
    max_approach_speed_mps: float = Field(
        2.0, gt=0.0, le=20.0, description="maximum speed towards any animal (Hartmann et al. 2021)"
    )
    max_approach_angle_deg: float = Field(
        45.0, gt=0.0, le=90.0, description="steepest descent angle near animals (Hartmann et al. 2021)"
    )
    approach_zone_m: float = Field(
        300.0, ge=0.0, le=5000.0, description="horizontal radius around an animal where approach limits apply"
    )
    allow_unsafe_limits: bool = Field(
        False, description="accept min_distance_m, min_agl_m or approach_zone_m of 0 (that limit switched off)"
    )
    cruise_speed_mps: float = Field(
        8.0,
        gt=0.0,
        le=30.0,
        description="fastest horizontal speed commanded, in any direction; an escape flies this fast",
    )
    max_climb_mps: float = Field(3.0, gt=0.0, le=10.0, description="fastest climb commanded")
    max_descent_mps: float = Field(2.0, gt=0.0, le=10.0, description="fastest descent commanded")
    braking_accel_mps2: float = Field(
        1.0, gt=0.0, le=10.0, description="deceleration assumed for the vehicle (keep below its real one)"
    )
    command_accel_mps2: float = Field(
        2.0, gt=0.0, le=20.0, description="fastest change of the commanded velocity (keep below the vehicle's)"
    )
    position_gain: float = Field(
        0.5, gt=0.0, le=5.0, description="velocity per metre of error when following a position setpoint (1/s)"
    )
    margin_m: float = Field(5.0, ge=0.0, le=100.0, description="buffer kept inside every distance limit")
    speed_margin_mps: float = Field(0.3, ge=0.0, le=5.0, description="buffer kept below the approach speed limit")
    angle_margin_deg: float = Field(5.0, ge=0.0, le=45.0, description="buffer kept below the approach angle")
    retreat_speed_mps: float = Field(
        3.0,
        gt=0.0,
        le=20.0,
        description="speed of moving away during a retreat, and the least speed back towards the geofence from outside",
    )
    retreat_climb_m: float = Field(
        10.0, ge=0.0, le=200.0, description="a retreat climbs to min_agl_m plus this before moving away"
    )
    memory_s: float = Field(
        120.0,
        gt=0.0,
        le=3600.0,
        description="every animal seen, confirmed or not, is avoided this long after it was last seen",
    )
    top_speed_mps: TopSpeeds = Field(
        default_factory=TopSpeeds,
        description="top speed per species: how fast an unseen animal's keep-out grows, and the speed "
        "assumed towards the vehicle when a track's speed or course is unknown",
    )
    memory_growth_cap_m: float = Field(
        50.0,
        ge=0.0,
        le=1000.0,
        description="an unseen animal's keep-out grows by its top speed times the time since it was seen, "
        "up to this; beyond it the governor assumes the animal stayed this close to where it was seen",
    )
    terrain_lookahead_s: float = Field(
        10.0,
        ge=0.0,
        le=60.0,
        description="with a DEM, min_agl_m holds above the highest ground under the vehicle and along this "
        "many seconds of its velocity (max_agl_m above the lowest)",
    )

    @model_validator(mode="after")
    def _consistent(self) -> "StandoffConfig":
        if not self.allow_unsafe_limits:
            for name in ("min_distance_m", "min_agl_m", "approach_zone_m"):
                if getattr(self, name) == 0.0:
                    raise ValueError(f"{name} = 0 switches that limit off: set allow_unsafe_limits: true to accept it")
        if self.min_agl_m + 2 * self.margin_m >= self.max_agl_m:
            raise ValueError(
                f"min_agl_m + 2*margin_m ({self.min_agl_m + 2 * self.margin_m}) "
                f"must be below max_agl_m ({self.max_agl_m})"
            )
        if self.speed_margin_mps >= self.max_approach_speed_mps:
            raise ValueError("speed_margin_mps must be below max_approach_speed_mps")
        if self.angle_margin_deg >= self.max_approach_angle_deg:
            raise ValueError("angle_margin_deg must be below max_approach_angle_deg")
        return self
