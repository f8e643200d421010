"""Animals are remembered, and an unseen one's keep-out grows (the governor's part)."""

from __future__ import annotations

import numpy as np

from autonomy.standoff import SafetyGovernor, StandoffConfig
from autonomy.types import GeoTrack, Setpoint, SetpointKind
from tests.autonomy.governor_harness import HOME, Behaviour, World, fly, governor_for, square_fence

OLD_APP_MEMORY_S = 5.0  # app.track_memory_s before: the app stopped passing a track on after this


def elephant_ahead(distance_m: float, walk_mps: float = 0.0) -> World:
    """An elephant ``distance_m`` north of the vehicle; it walks at the vehicle at ``walk_mps`` once out of view."""
    return World(
        vehicle_pos=np.array([0.0, 0.0, -80.0]),
        vehicle_vel=np.zeros(3),
        animal_pos=np.array([[distance_m, 0.0]]),
        animal_vel=np.zeros((1, 2)),
        behaviour=np.array([Behaviour.PURSUE if walk_mps else Behaviour.STILL]),
        speed=np.array([walk_mps]),
        species=["elephant"],
        fence_ne=square_fence(2000.0),
    )


def fly_north(world: World, governor: SafetyGovernor, seen_until_s: float, duration_s: float, keep):
    """The mission flies north over the elephant's place; the camera sees it only until ``seen_until_s``."""

    def propose(w: World, t: float) -> Setpoint:
        w.hidden[:] = t >= seen_until_s
        return Setpoint(t, SetpointKind.POSITION_NED, 1500.0, 0.0, -80.0, 0.0)

    return fly(world, governor, propose, duration_s, keep=keep)


def test_a_stationary_elephant_out_of_view_for_15_s_and_more_is_still_avoided():
    # Seen for the first second only, 130 m ahead: the vehicle reaches its place about 15 s later.
    world = elephant_ahead(130.0)
    governor = governor_for(world)
    flight = fly_north(world, governor, seen_until_s=1.0, duration_s=60.0, keep=governor.remembers)
    print(f"stationary elephant, out of view after 1 s: closest approach {flight.closest_m:.1f} m")
    assert flight.violations == []
    assert flight.closest_m >= StandoffConfig().min_distance_m


def test_remembers_every_track_for_memory_s():
    governor = SafetyGovernor(HOME, StandoffConfig())
    track = GeoTrack(1, "zebra", False, HOME.lat_deg, HOME.lon_deg, HOME.alt_amsl_m, 2.0, 0.0, 0.0, 0.0, 10.0)
    assert StandoffConfig().memory_s >= 120.0
    assert governor.remembers(track, 10.0 + StandoffConfig().memory_s)
    assert not governor.remembers(track, 10.0 + StandoffConfig().memory_s + 0.1)


def test_an_unseen_animals_keep_out_grows_at_its_species_top_speed():
    # Reported standing still, the elephant walks at the hovering vehicle once out of view. Its
    # last report says it cannot have moved; only the growth at the species' top speed keeps
    # the vehicle away while the walk stays within memory_growth_cap_m.
    cfg = StandoffConfig()
    world = elephant_ahead(120.0, walk_mps=2.0)
    world.behaviour[:] = Behaviour.STILL
    governor = governor_for(world)
    walk_s = (cfg.memory_growth_cap_m - 10.0) / 2.0

    def propose(w: World, t: float) -> Setpoint:
        if t >= 0.5:  # the report just made was the last: it starts walking unseen
            w.hidden[:] = True
            w.behaviour[:] = Behaviour.PURSUE
        return Setpoint(t, SetpointKind.POSITION_NED, 0.0, 0.0, -80.0, 0.0)

    flight = fly(world, governor, propose, walk_s)
    print(f"unseen elephant walking in at 2 m/s for {walk_s:.0f} s: closest approach {flight.closest_m:.1f} m")
    assert flight.violations == []
    assert flight.closest_m >= cfg.min_distance_m


def test_the_keep_out_of_each_track_is_the_standoff_its_margin_its_error_and_its_growth_since_seen():
    # The radius the return route and the camera keep clear: 100 m + 5 m margin + error_m + top speed x time
    # unseen, capped at 50 m. A zebra (17.9 m/s) with 2 m error seen at 10 s; a giraffe (14.3) with 3 m at 12 s.
    governor = SafetyGovernor(HOME, StandoffConfig())

    def seen(track_id, species, error_m, at_s):
        return GeoTrack(
            track_id, species, True, HOME.lat_deg, HOME.lon_deg, HOME.alt_amsl_m, error_m, 0.0, 0.0, 0, at_s
        )

    tracks = [seen(1, "zebra", 2.0, 10.0), seen(2, "giraffe", 3.0, 12.0)]
    np.testing.assert_allclose(governor.keep_out_m(tracks, 12.0), [105.0 + 2.0 + 2 * 17.9, 105.0 + 3.0])
    np.testing.assert_allclose(governor.keep_out_m(tracks, 14.0), [105.0 + 2.0 + 50.0, 105.0 + 3.0 + 2 * 14.3])
