"""Geotagging against independent trigonometry for known poses and pixels."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pymap3d
import pytest

from autonomy.config import load_config
from autonomy.geotag import GeotagConfig, Geotagger
from autonomy.standoff_config import TopSpeeds
from autonomy.telemetry import RawFields, build_state
from autonomy.types import GimbalFrame, VehicleState
from perception.camera import CameraConfig, CameraMount
from perception.configuration import ConfigError
from perception.types import Track

LAT, LON, GROUND = -0.35, 36.90, 1780.0
CAMERA = CameraConfig(width=1920, height=1080, hfov_deg=70.0)
F = (1920 / 2) / math.tan(math.radians(35.0))
CX, CY = 960.0, 540.0


def pose(
    height=100.0,
    pitch=-90.0,
    yaw=0.0,
    frame=GimbalFrame.EARTH,
    vehicle_yaw=0.0,
    vehicle_pitch=0.0,
    time_s=0.0,
    lat=LAT,
    lon=LON,
    **flags,
) -> VehicleState:
    return VehicleState(
        time_s=time_s,
        lat_deg=lat,
        lon_deg=lon,
        alt_amsl_m=GROUND + height,
        alt_rel_m=height,
        vel_ned_mps=(0.0, 0.0, 0.0),
        roll_deg=0.0,
        pitch_deg=vehicle_pitch,
        yaw_deg=vehicle_yaw,
        gimbal_pitch_deg=pitch,
        gimbal_yaw_deg=yaw,
        gimbal_frame=frame,
        **flags,
    )


def ned_of(fix, state: VehicleState) -> tuple[float, float]:
    n, e, _ = pymap3d.geodetic2ned(fix.lat_deg, fix.lon_deg, GROUND, state.lat_deg, state.lon_deg, GROUND)
    return float(n), float(e)


def test_nadir_centre_pixel_is_directly_below():
    state = pose(height=100.0)
    fix = Geotagger(CAMERA).locate(CX, CY, state)
    assert ned_of(fix, state) == pytest.approx((0.0, 0.0), abs=1e-3)
    assert fix.alt_amsl_m == pytest.approx(GROUND)
    assert fix.slant_range_m == pytest.approx(100.0)


def test_nadir_offset_pixel_lands_by_similar_triangles():
    # Looking straight down with the image top to the north: right is east, down is south.
    state = pose(height=120.0)
    du, dv = 500.0, 300.0
    fix = Geotagger(CAMERA).locate(CX + du, CY + dv, state)
    assert ned_of(fix, state) == pytest.approx((-120.0 * dv / F, 120.0 * du / F), abs=1e-3)


@pytest.mark.parametrize("depression", [20.0, 35.0, 60.0])
def test_oblique_view_east_lands_at_height_over_tan(depression):
    state = pose(height=80.0, pitch=-depression, yaw=90.0)
    dv = 200.0  # rows below the centre look further down
    fix = Geotagger(CAMERA).locate(CX, CY + dv, state)
    angle = math.radians(depression) + math.atan(dv / F)
    north, east = ned_of(fix, state)
    assert north == pytest.approx(0.0, abs=1e-3)
    assert east == pytest.approx(80.0 / math.tan(angle), abs=1e-3)
    assert fix.slant_range_m == pytest.approx(80.0 / math.sin(angle), rel=1e-9)


def test_vehicle_frame_yaw_adds_vehicle_heading():
    earth = pose(height=80.0, pitch=-40.0, yaw=135.0)
    vehicle = pose(height=80.0, pitch=-40.0, yaw=45.0, frame=GimbalFrame.VEHICLE, vehicle_yaw=90.0)
    tagger = Geotagger(CAMERA)
    a, b = tagger.locate(CX + 100, CY - 50, earth), tagger.locate(CX + 100, CY - 50, vehicle)
    assert (a.lat_deg, a.lon_deg) == pytest.approx((b.lat_deg, b.lon_deg), abs=1e-12)


def test_unstabilised_mount_adds_the_vehicle_pitch():
    # Nose up 10 degrees with the mount at -40 looks 30 degrees below the horizon, to the north.
    state = pose(height=80.0, pitch=-40.0, yaw=0.0, frame=GimbalFrame.VEHICLE, vehicle_pitch=10.0)
    fix = Geotagger(CAMERA, GeotagConfig(gimbal_stabilized=False)).locate(CX, CY, state)
    assert ned_of(fix, state) == pytest.approx((80.0 / math.tan(math.radians(30.0)), 0.0), abs=1e-3)


def test_distorted_pixel_is_undistorted_before_casting():
    camera = CameraConfig(width=1920, height=1080, hfov_deg=70.0, distortion=(-0.2, 0.05, 0.001, -0.001, 0.0))
    state = pose(height=100.0)
    # A ground point 40 m north, 30 m east of nadir, in camera coordinates (x east, y south, z down).
    ground_in_camera = np.array([[30.0, -40.0, 100.0]])
    pixel, _ = cv2.projectPoints(
        ground_in_camera, np.zeros(3), np.zeros(3), camera.matrix, np.asarray(camera.distortion)
    )
    fix = Geotagger(camera).locate(*pixel[0, 0], state)
    assert ned_of(fix, state) == pytest.approx((40.0, 30.0), abs=0.05)


def test_error_estimate_grows_off_nadir():
    tagger = Geotagger(CAMERA)
    errors = [tagger.locate(CX, CY, pose(height=100.0, pitch=-p)).error_m for p in (90, 75, 60, 45, 30, 15)]
    assert all(b > a for a, b in zip(errors, errors[1:])), errors
    nadir = GeotagConfig()
    # At nadir only the tilt and the GNSS terms remain: sqrt(2) * h * sigma_tilt, with the position sigma.
    expected = math.hypot(math.sqrt(2) * 100.0 * math.radians(nadir.attitude_sigma_deg), nadir.position_sigma_m)
    assert errors[0] == pytest.approx(expected, rel=1e-6)


def scattered_fixes(tagger: Geotagger, state: VehicleState, rng: np.random.Generator, samples: int):
    """Where the centre pixel lands when the camera, the height and the position are wrong by the
    configured sigmas: the optical axis off by attitude_sigma_deg up-down (the gimbal's pitch) and
    sideways (a pixel offset), the heading by yaw_sigma_deg, the height above ground by altitude_sigma_m
    and the position by position_sigma_m horizontally. Returns north-east metres from the true fix."""
    cfg = tagger.config
    truth = tagger.locate(CX, CY, state)
    tilt = np.radians(cfg.attitude_sigma_deg)
    out = []
    for _ in range(samples):
        dh = rng.normal(0.0, cfg.altitude_sigma_m)
        dn, de = rng.normal(0.0, cfg.position_sigma_m / math.sqrt(2.0), 2)
        lat, lon, _ = pymap3d.ned2geodetic(dn, de, 0.0, state.lat_deg, state.lon_deg, state.alt_amsl_m)
        wrong = pose(
            height=state.alt_rel_m + dh,
            pitch=state.gimbal_pitch_deg + rng.normal(0.0, cfg.attitude_sigma_deg),
            yaw=state.gimbal_yaw_deg + rng.normal(0.0, cfg.yaw_sigma_deg),
            lat=float(lat),
            lon=float(lon),
        )
        fix = tagger.locate(CX + F * math.tan(rng.normal(0.0, tilt)), CY, wrong)
        n, e, _ = pymap3d.geodetic2ned(fix.lat_deg, fix.lon_deg, GROUND, truth.lat_deg, truth.lon_deg, GROUND)
        out.append((n, e))
    return truth, np.array(out)


@pytest.mark.parametrize(
    "config",
    [
        GeotagConfig(),
        GeotagConfig(attitude_sigma_deg=0.2, yaw_sigma_deg=3.0, altitude_sigma_m=2.0, position_sigma_m=1.5),
        # The height error dominates: it moves an oblique fix along the line of sight by tan(off nadir) x dh.
        GeotagConfig(attitude_sigma_deg=0.05, yaw_sigma_deg=0.1, altitude_sigma_m=5.0, position_sigma_m=0.2),
    ],
    ids=["default", "poor-heading", "poor-height"],
)
@pytest.mark.parametrize("off_nadir", [30.0, 45.0, 60.0])
def test_error_estimate_matches_a_monte_carlo_over_the_configured_errors(config, off_nadir):
    # error_m is the root-mean-square horizontal miss; 1000 draws give it within about 3 %.
    tagger = Geotagger(CAMERA, config)
    state = pose(height=100.0, pitch=off_nadir - 90.0, yaw=30.0)
    truth, misses = scattered_fixes(tagger, state, np.random.default_rng(int(off_nadir)), samples=1000)
    rms = math.sqrt(float(np.mean(np.sum(misses**2, axis=1))))
    assert truth.error_m == pytest.approx(rms, rel=0.06)


@pytest.mark.parametrize("pitch", [10.0, 0.0, -0.5])
def test_rays_at_or_above_the_horizon_are_rejected(pitch):
    assert Geotagger(CAMERA).locate(CX, CY, pose(height=100.0, pitch=pitch)) is None


def test_rays_beyond_max_range_are_rejected():
    tagger = Geotagger(CAMERA, GeotagConfig(max_range_m=1000.0))
    assert tagger.locate(CX, CY, pose(height=100.0, pitch=-6.0)) is not None  # about 957 m
    assert tagger.locate(CX, CY, pose(height=100.0, pitch=-5.0)) is None  # about 1147 m


class Plateau:
    """Terrain 20 m above home ground everywhere north of home, flat at home height elsewhere."""

    def ground_amsl_m(self, lat_deg: float, lon_deg: float) -> float:
        return GROUND + 20.0 if lat_deg > LAT else GROUND


def test_terrain_source_raises_the_ground():
    state = pose(height=100.0, pitch=-45.0, yaw=0.0)
    fix = Geotagger(CAMERA, terrain=Plateau()).locate(CX, CY, state)
    assert fix.alt_amsl_m == pytest.approx(GROUND + 20.0)
    assert ned_of(fix, state)[0] == pytest.approx(80.0, abs=0.1)


def nadir_pixel(north: float, east: float, height: float) -> tuple[float, float]:
    return CX + F * east / height, CY - F * north / height


def box_at(north: float, east: float, height: float, track_id: int = 1, confident: bool = True) -> Track:
    u, v = nadir_pixel(north, east, height)
    return Track(track_id, (u - 10, v - 10, u + 10, v + 10), 22, "zebra", np.zeros((0, 2)), 0.9, confident, 5)


@pytest.mark.parametrize("anchor, row_below_centre", [("center", 0.0), ("bottom_center", 40.0)])
def test_pixel_anchor_picks_the_box_point_that_is_geotagged(anchor, row_below_centre):
    # A box 20 px wide and 80 px tall, centred on the pixel above a point 30 m north and 20 m east of nadir.
    height = 100.0
    u, v = nadir_pixel(30.0, 20.0, height)
    box = Track(1, (u - 10, v - 40, u + 10, v + 40), 22, "zebra", np.zeros((0, 2)), 0.9, True, 5)
    state = pose(height=height)
    (geo,) = Geotagger(CAMERA, GeotagConfig(pixel_anchor=anchor)).update([box], state)
    # Looking straight down, image rows below the centre lie south, by similar triangles.
    assert ned_of(geo, state) == pytest.approx((30.0 - height * row_below_centre / F, 20.0), abs=1e-3)


def test_geotagger_smooths_ground_speed_and_course():
    tagger = Geotagger(CAMERA, GeotagConfig(velocity_time_constant_s=1.0))
    out = []
    for k in range(60):
        t = k * 0.2
        # Walking south-east at 2 m/s: 1.414 m/s south and east.
        north, east = -math.sqrt(2) * t, math.sqrt(2) * t
        out = tagger.update([box_at(north, east, 100.0)], pose(height=100.0, time_s=t))
    (geo,) = out
    assert geo.track_id == 1 and geo.species == "zebra" and geo.confident
    assert geo.ground_speed_mps == pytest.approx(2.0, rel=0.01)
    assert geo.course_deg == pytest.approx(135.0, abs=0.5)
    assert geo.first_seen_s == 0.0 and geo.last_seen_s == pytest.approx(59 * 0.2)


def test_a_zebra_at_full_gallop_is_followed_fix_by_fix():
    tagger = Geotagger(CAMERA, GeotagConfig(velocity_time_constant_s=1.0))
    for k in range(20):
        # 17 m/s, just under the 17.9 m/s zebra top speed, due east.
        (geo,) = tagger.update([box_at(0.0, 17.0 * 0.2 * k, 100.0)], pose(height=100.0, time_s=0.2 * k))
    assert geo.last_seen_s == pytest.approx(19 * 0.2)
    assert tagger.jumps_rejected == 0


def test_a_fix_further_than_the_animal_could_run_is_a_tracking_error_not_a_sighting():
    # Walking north at 1 m/s, then one frame's box lands 40 m east (LK dragged onto the ground as the camera
    # turned): a zebra covers at most 3.6 m in 0.2 s, so that fix is not reported and the track keeps its last.
    tagger = Geotagger(CAMERA, GeotagConfig(velocity_time_constant_s=1.0))
    for k in range(10):
        (walking,) = tagger.update([box_at(0.2 * k, 0.0, 100.0)], pose(height=100.0, time_s=0.2 * k))
    assert tagger.update([box_at(2.0, 40.0, 100.0)], pose(height=100.0, time_s=2.0)) == []
    assert tagger.jumps_rejected == 1
    (back,) = tagger.update([box_at(2.2, 0.0, 100.0)], pose(height=100.0, time_s=2.2))
    assert back.last_seen_s == pytest.approx(2.2) and back.first_seen_s == 0.0
    assert ned_of(back, pose(height=100.0)) == pytest.approx((2.2, 0.0), abs=0.05)
    assert back.ground_speed_mps < 1.5 and back.course_deg == pytest.approx(0.0, abs=5.0)
    assert walking.last_seen_s == pytest.approx(1.8)


def test_geotagger_stops_while_telemetry_is_stale():
    tagger = Geotagger(CAMERA)
    assert tagger.update([box_at(0, 0, 100.0)], pose(height=100.0, stale=True)) == []
    assert len(tagger.update([box_at(0, 0, 100.0)], pose(height=100.0))) == 1


@pytest.mark.parametrize("stabilized", [True, False])
def test_agrees_with_the_simulators_forward_projection(stabilized):
    """Ground points projected by the renderer's camera model geotag back to themselves."""
    geometry = pytest.importorskip("sim.world.geometry")
    frame = geometry.GeodeticFrame(lat_deg=LAT, lon_deg=LON, ground_alt_amsl_m=GROUND)
    rng = np.random.default_rng(3)
    tagger = Geotagger(CAMERA, GeotagConfig(gimbal_stabilized=stabilized))
    checked = 0
    for _ in range(20):
        angles = dict(
            roll_deg=rng.uniform(-8, 8),
            pitch_deg=rng.uniform(-8, 8),
            yaw_deg=rng.uniform(0, 360),
            gimbal_pitch_deg=rng.uniform(-90, -30),
            gimbal_yaw_deg=rng.uniform(-60, 60),
        )
        up = rng.uniform(60, 120)
        cam = geometry.CameraPose(0.0, 0.0, up, gimbal_frame="earth" if stabilized else "body", **angles)
        view = geometry.PinholeView(cam, CAMERA)
        u, v = rng.uniform(100, 1820), rng.uniform(100, 980)
        # Where that pixel's ray meets the ground, from the renderer's homography.
        east, north, w = np.linalg.solve(view.plane_homography(0.0), np.array([u, v, 1.0]))
        lat, lon, _ = frame.to_geodetic(east / w, north / w, 0.0)
        vlat, vlon, valt = frame.to_geodetic(0.0, 0.0, up)
        state = VehicleState(
            0.0,
            float(vlat),
            float(vlon),
            float(valt),
            up,
            (0.0, 0.0, 0.0),
            angles["roll_deg"],
            angles["pitch_deg"],
            angles["yaw_deg"],
            gimbal_pitch_deg=angles["gimbal_pitch_deg"],
            gimbal_yaw_deg=angles["gimbal_yaw_deg"],
            gimbal_frame=GimbalFrame.EARTH if stabilized else GimbalFrame.VEHICLE,
        )
        if w <= 0:  # the pixel looks above the horizon
            continue
        fix = tagger.locate(u, v, state)
        n, e, _ = pymap3d.geodetic2ned(fix.lat_deg, fix.lon_deg, GROUND, float(lat), float(lon), GROUND)
        assert math.hypot(n, e) < 1e-5 * fix.slant_range_m, (n, e, fix.slant_range_m)
        checked += 1
    assert checked >= 15


def without_gimbal(height: float = 100.0, roll: float = 0.0, pitch: float = 0.0, yaw: float = 0.0) -> VehicleState:
    """A state as telemetry builds it when no gimbal attitude ever came: the gimbal group is NaN and invalid."""
    return build_state(
        RawFields(
            time_s=0.0,
            lat_deg=LAT,
            lon_deg=LON,
            alt_amsl_m=GROUND + height,
            alt_rel_m=height,
            vel_ned_mps=(0.0, 0.0, 0.0),
            roll_deg=roll,
            pitch_deg=pitch,
            yaw_deg=yaw,
        )
    )


def fixed(pitch: float, yaw: float) -> CameraConfig:
    return CAMERA.model_copy(update={"mount": CameraMount.FIXED, "mount_pitch_deg": pitch, "mount_yaw_deg": yaw})


def test_gimbal_mount_without_gimbal_attitude_cannot_geotag_and_says_why():
    state = without_gimbal()
    assert state.valid and not state.gimbal_valid
    tagger = Geotagger(CAMERA)
    assert "gimbal" in tagger.unavailable(state)
    assert tagger.update([box_at(0, 0, 100.0)], state) == []
    assert tagger.unavailable(pose(height=100.0)) is None
    assert tagger.unavailable(pose(height=100.0, stale=True)) == "vehicle state stale"


def test_fixed_mount_geotags_without_gimbal_attitude_and_tilts_with_the_body():
    # A downward camera on a vehicle pitched 10 degrees nose up looks 10 degrees ahead of nadir.
    state = without_gimbal(height=100.0, pitch=10.0)
    tagger = Geotagger(fixed(pitch=-90.0, yaw=0.0), GeotagConfig(gimbal_stabilized=True))
    assert tagger.unavailable(state) is None
    fix = tagger.locate(CX, CY, state)
    assert ned_of(fix, state) == pytest.approx((100.0 * math.tan(math.radians(10.0)), 0.0), abs=1e-3)
    (geo,) = tagger.update([box_at(0, 0, 100.0)], state)
    assert (geo.lat_deg, geo.lon_deg) == pytest.approx((fix.lat_deg, fix.lon_deg), abs=1e-9)


def test_fixed_mount_yaw_is_relative_to_the_nose():
    # Heading 30, camera turned 90 to the right at 40 down: it looks along bearing 120, 40 below the horizon.
    state = without_gimbal(height=80.0, yaw=30.0)
    fix = Geotagger(fixed(pitch=-40.0, yaw=90.0)).locate(CX, CY, state)
    distance = 80.0 / math.tan(math.radians(40.0))
    bearing = math.radians(120.0)
    assert ned_of(fix, state) == pytest.approx((distance * math.cos(bearing), distance * math.sin(bearing)), abs=1e-3)


def test_camera_mount_is_configured_and_checked(tmp_path):
    good = tmp_path / "fixed.yaml"
    good.write_text("camera:\n  mount: fixed\n  mount_pitch_deg: -60\n  mount_yaw_deg: 15\n")
    camera = load_config(good).camera
    assert (camera.mount, camera.mount_pitch_deg, camera.mount_yaw_deg) == (CameraMount.FIXED, -60.0, 15.0)
    for text, key in (
        ("mount: glued", "camera.mount"),
        ("mount_pitch_deg: -120", "camera.mount_pitch_deg"),
        ("mount_yaw_deg: 200", "camera.mount_yaw_deg"),
    ):
        bad = tmp_path / "bad.yaml"
        bad.write_text(f"camera:\n  {text}\n")
        with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
            load_config(bad)


@pytest.mark.parametrize(
    "before, after, expected_deg_s",
    [
        (dict(pitch=-30.0), dict(pitch=-45.0), 75.0),  # a gimbal slewing down 15 degrees in 0.2 s
        (dict(pitch=-45.0, yaw=10.0), dict(pitch=-45.0, yaw=10.0), 0.0),  # steady
        (
            dict(pitch=-90.0, vehicle_yaw=0.0, frame=GimbalFrame.VEHICLE),
            dict(pitch=-90.0, vehicle_yaw=40.0, frame=GimbalFrame.VEHICLE),
            0.0,
        ),
    ],
    ids=["slew", "steady", "nadir-yaw"],
)
def test_camera_rate_is_the_turn_of_the_optical_axis(before, after, expected_deg_s):
    geotagger = Geotagger(CAMERA)
    rate = geotagger.camera_rate_deg_s(pose(time_s=1.0, **before), pose(time_s=1.2, **after))
    assert rate == pytest.approx(expected_deg_s, abs=1e-6)


def test_a_fixed_camera_on_a_turning_vehicle_turns_with_it():
    camera = CAMERA.model_copy(update={"mount": CameraMount.FIXED, "mount_pitch_deg": 0.0})
    geotagger = Geotagger(camera)
    # A forward-looking camera on a vehicle yawing 20 degrees in half a second: 40 degrees a second.
    rate = geotagger.camera_rate_deg_s(pose(time_s=0.0, vehicle_yaw=0.0), pose(time_s=0.5, vehicle_yaw=20.0))
    assert rate == pytest.approx(40.0, abs=1e-6)


def _followed(tagger: Geotagger, fixes) -> list:
    """Geotag one zebra at each (time, north, east) from 100 m straight up; what each update returned."""
    return [tagger.update([box_at(north, east, 100.0)], pose(height=100.0, time_s=t)) for t, north, east in fixes]


@pytest.mark.parametrize("axis", [(1.0, 0.0), (0.0, 1.0)], ids=["north", "east"])
def test_a_jump_is_bounded_by_the_top_speed_and_three_sigma_of_both_fixes(axis):
    (first,) = Geotagger(CAMERA).update([box_at(0.0, 0.0, 100.0)], pose(height=100.0))
    # Both fixes have the nadir error: the bound is 17.9 m/s x 0.2 s + 3 x sqrt(2) x error_m (9.2 m here).
    reach = TopSpeeds().of("zebra") * 0.2 + 3.0 * math.hypot(first.error_m, first.error_m)
    for distance, accepted in ((reach - 0.3, True), (reach + 0.3, False)):
        tagger = Geotagger(CAMERA)
        results = _followed(tagger, [(0.0, 0.0, 0.0), (0.2, distance * axis[0], distance * axis[1])])
        assert bool(results[1]) is accepted, (distance, reach)
        assert tagger.jumps_rejected == (0 if accepted else 1)


def test_every_rejected_jump_is_counted():
    tagger = Geotagger(CAMERA)
    results = _followed(tagger, [(0.0, 0.0, 0.0), (0.2, 40.0, 0.0), (0.4, -40.0, 0.0), (0.6, 0.0, 0.5)])
    assert [len(r) for r in results] == [1, 0, 0, 1]
    assert tagger.jumps_rejected == 2


def test_a_second_fix_at_the_same_time_leaves_speed_and_course_alone():
    tagger = Geotagger(CAMERA, GeotagConfig(velocity_time_constant_s=1.0))
    (_, (moving,), (again,)) = _followed(tagger, [(0.0, 0.0, 0.0), (1.0, 1.0, 0.0), (1.0, 1.2, 0.0)])
    assert math.isfinite(again.ground_speed_mps)
    assert (again.ground_speed_mps, again.course_deg) == pytest.approx((moving.ground_speed_mps, moving.course_deg))


def test_speed_is_smoothed_with_the_configured_time_constant():
    # From rest, 1 m north in 0.5 s (2 m/s): the estimate moves (1 - exp(-0.5 / 2)) of the way there.
    tagger = Geotagger(CAMERA, GeotagConfig(velocity_time_constant_s=2.0))
    (_, (moved,)) = _followed(tagger, [(0.0, 0.0, 0.0), (0.5, 1.0, 0.0)])
    assert moved.ground_speed_mps == pytest.approx(2.0 * (1.0 - math.exp(-0.25)), rel=1e-3)
    assert moved.course_deg == pytest.approx(0.0, abs=1e-6)


def test_a_track_is_forgotten_only_once_unseen_for_longer_than_forget_after_s():
    tagger = Geotagger(CAMERA, GeotagConfig(forget_after_s=20.0))
    # Seen every 5 s for 30 s: never 20 s unseen, so the first sighting stands.
    results = _followed(tagger, [(float(t), 0.0, 0.0) for t in range(0, 35, 5)])
    assert results[-1][0].first_seen_s == 0.0
    # Unseen for exactly 20 s it is still remembered; for 20.5 s it is a new sighting.
    assert _followed(tagger, [(50.0, 0.0, 0.0)])[0][0].first_seen_s == 0.0
    assert _followed(tagger, [(70.5, 0.0, 0.0)])[0][0].first_seen_s == 70.5


@pytest.mark.parametrize(
    "flags, reason",
    [
        (dict(position_valid=False), "vehicle position invalid"),
        (dict(attitude_valid=False), "vehicle attitude invalid"),
        (dict(gimbal_valid=False), "no fresh gimbal attitude"),
    ],
)
def test_each_reason_geotagging_stops_is_named(flags, reason):
    tagger = Geotagger(CAMERA)
    assert tagger.unavailable(pose(height=100.0, **flags)) == reason
    assert tagger.update([box_at(0, 0, 100.0)], pose(height=100.0, **flags)) == []


def test_camera_rate_over_no_time_is_zero_and_a_still_camera_never_errs():
    tagger = Geotagger(CAMERA)
    assert tagger.camera_rate_deg_s(pose(time_s=1.0, pitch=-30.0), pose(time_s=1.0, pitch=-60.0)) == 0.0
    for pitch, yaw in ((-90.0, 0.0), (-37.0, 123.0), (-5.0, -71.0), (-62.5, 179.0)):
        still = pose(pitch=pitch, yaw=yaw, time_s=0.0)
        assert tagger.camera_rate_deg_s(still, pose(pitch=pitch, yaw=yaw, time_s=0.1)) == pytest.approx(0.0, abs=1e-5)


def test_a_stabilised_gimbal_holds_its_view_while_the_vehicle_pitches():
    # Gimbal angles reported relative to the vehicle, stabilised (the default): its roll and pitch are
    # horizon-referenced, so a nose-up pitch of 10 degrees neither moves the nadir fix nor turns the camera.
    tagger = Geotagger(CAMERA)
    level, pitched = pose(frame=GimbalFrame.VEHICLE), pose(frame=GimbalFrame.VEHICLE, vehicle_pitch=10.0, time_s=0.2)
    assert ned_of(tagger.locate(CX, CY, pitched), pitched) == pytest.approx((0.0, 0.0), abs=1e-6)
    assert tagger.camera_rate_deg_s(level, pitched) == pytest.approx(0.0, abs=1e-6)
    # Not stabilised, the body's pitch tilts the same view 10 degrees ahead, and the camera turned 50 deg/s.
    loose = Geotagger(CAMERA, GeotagConfig(gimbal_stabilized=False))
    ahead = 100.0 * math.tan(math.radians(10.0))
    assert ned_of(loose.locate(CX, CY, pitched), pitched) == pytest.approx((ahead, 0.0), abs=1e-3)
    assert loose.camera_rate_deg_s(level, pitched) == pytest.approx(50.0, abs=1e-6)
    # Angles reported in the earth frame are horizon-referenced whatever the setting.
    earth = pose(vehicle_pitch=10.0)
    assert ned_of(loose.locate(CX, CY, earth), earth) == pytest.approx((0.0, 0.0), abs=1e-6)


def test_a_fixed_downward_camera_maps_its_whole_image_by_similar_triangles():
    # The mount has no roll: a pixel at the image's right edge is due east (x = h tan 35 = 70 m), not rotated.
    state = without_gimbal(height=100.0)
    fix = Geotagger(fixed(pitch=-90.0, yaw=0.0)).locate(1920.0, CY, state)
    assert ned_of(fix, state) == pytest.approx((0.0, 100.0 * math.tan(math.radians(35.0))), abs=1e-3)


def test_a_camera_half_a_metre_above_the_ground_still_geotags():
    fix = Geotagger(CAMERA).locate(CX, CY, pose(height=0.5))
    assert fix is not None and fix.slant_range_m == pytest.approx(0.5)


class Slope:
    """Ground rising 1 m for every 10 m east of home (level north-south)."""

    def ground_amsl_m(self, lat_deg: float, lon_deg: float) -> float:
        _, east, _ = pymap3d.geodetic2ned(lat_deg, lon_deg, GROUND, LAT, LON, GROUND)
        return GROUND + 0.1 * float(east)


def test_an_oblique_ray_meets_sloping_terrain_where_the_heights_agree():
    # 45 degrees down towards the east from 100 m: the ground rises to meet the ray at x = 100 - 0.1 x,
    # x = 90.9 m, 9.09 m above home ground.
    state = pose(height=100.0, pitch=-45.0, yaw=90.0)
    fix = Geotagger(CAMERA, terrain=Slope()).locate(CX, CY, state)
    assert ned_of(fix, state) == pytest.approx((0.0, 100.0 / 1.1), abs=0.05)
    assert fix.alt_amsl_m == pytest.approx(GROUND + 10.0 / 1.1, abs=0.01)
    assert fix.off_nadir_deg == pytest.approx(45.0)
    assert fix.slant_range_m == pytest.approx(math.hypot(100.0 / 1.1, 100.0 / 1.1), abs=0.05)
