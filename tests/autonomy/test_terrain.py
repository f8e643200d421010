"""DEM terrain from GeoTIFF files written here, against analytic elevations and ray intersections."""

from __future__ import annotations

import math

import numpy as np
import pymap3d
import pytest
import tifffile
from scipy.optimize import brentq

from autonomy.geotag import GeotagConfig, Geotagger
from autonomy.terrain import DemError, DemTerrain
from autonomy.types import GimbalFrame, VehicleState
from perception.camera import CameraConfig

LAT, LON = -0.35, 36.90
STEP_DEG = 0.0001  # about 11 m
SIZE = 60
NODATA = -9999.0
# Tilted plane: rises eastwards and falls northwards, in metres per degree.
BASE_M, EAST_SLOPE, NORTH_SLOPE = 1780.0, 16000.0, -6000.0  # about 14 % and 5 %
CAMERA = CameraConfig(width=1920, height=1080, hfov_deg=70.0)


def plane_m(lat_deg, lon_deg):
    return BASE_M + EAST_SLOPE * (lon_deg - LON) + NORTH_SLOPE * (lat_deg - LAT)


def geokeys(model_type=2, geographic=4326, raster_type=1):
    keys = [(1024, 0, 1, model_type), (1025, 0, 1, raster_type)]
    if model_type == 2:
        keys.append((2048, 0, 1, geographic))
    else:
        keys.append((3072, 0, 1, 32737))  # UTM 37S
    header = [1, 1, 0, len(keys)]
    return header + [v for key in keys for v in key]


def write_dem(path, heights, west_deg, north_deg, model_type=2, geographic=4326, raster_type=1, nodata=None):
    tags = [
        (33550, "d", 3, (STEP_DEG, STEP_DEG, 0.0), False),
        (33922, "d", 6, (0.0, 0.0, 0.0, west_deg, north_deg, 0.0), False),
        (
            34735,
            "H",
            len(geokeys(model_type, geographic, raster_type)),
            geokeys(model_type, geographic, raster_type),
            False,
        ),
    ]
    if nodata is not None:
        tags.append((42113, "s", 0, f"{nodata:g}", False))
    tifffile.imwrite(path, heights.astype(np.float32), extratags=tags)
    return path


@pytest.fixture()
def plane_dem(tmp_path):
    # PixelIsArea: pixel (r, c) centre lies half a step in from the tiepoint corner.
    west, north = LON - SIZE / 2 * STEP_DEG, LAT + SIZE / 2 * STEP_DEG
    rows, cols = np.mgrid[0:SIZE, 0:SIZE]
    heights = plane_m(north - (rows + 0.5) * STEP_DEG, west + (cols + 0.5) * STEP_DEG)
    return write_dem(tmp_path / "plane.tif", heights, west, north)


def test_sampling_matches_the_analytic_plane(plane_dem):
    dem = DemTerrain.from_geotiff(plane_dem)
    rng = np.random.default_rng(7)
    half = (SIZE / 2 - 1) * STEP_DEG
    for lat, lon in zip(LAT + rng.uniform(-half, half, 50), LON + rng.uniform(-half, half, 50)):
        # float32 storage of ~1780 m limits agreement to about a millimetre.
        assert dem.ground_amsl_m(lat, lon) == pytest.approx(plane_m(lat, lon), abs=2e-3)


def test_bilinear_interpolates_between_pixel_centres(tmp_path):
    heights = np.array([[0.0, 10.0], [20.0, 40.0]])
    path = write_dem(tmp_path / "tiny.tif", heights, LON, LAT, raster_type=2)  # PixelIsPoint
    dem = DemTerrain.from_geotiff(path)
    assert dem.ground_amsl_m(LAT, LON) == pytest.approx(0.0)
    assert dem.ground_amsl_m(LAT - STEP_DEG, LON + STEP_DEG) == pytest.approx(40.0)
    assert dem.ground_amsl_m(LAT - STEP_DEG / 2, LON + STEP_DEG / 2) == pytest.approx(17.5, abs=1e-4)
    assert dem.ground_amsl_m(LAT - STEP_DEG / 4, LON) == pytest.approx(5.0, abs=1e-4)


def test_nodata_and_outside_coverage_are_nan(tmp_path):
    heights = np.full((4, 4), 100.0)
    heights[0, 0] = NODATA
    path = write_dem(tmp_path / "holes.tif", heights, LON, LAT, raster_type=2, nodata=NODATA)
    dem = DemTerrain.from_geotiff(path)
    assert math.isnan(dem.ground_amsl_m(LAT - 0.5 * STEP_DEG, LON + 0.5 * STEP_DEG))
    assert dem.ground_amsl_m(LAT - 2.5 * STEP_DEG, LON + 2.5 * STEP_DEG) == pytest.approx(100.0)
    assert math.isnan(dem.ground_amsl_m(LAT + STEP_DEG, LON))
    assert math.isnan(dem.ground_amsl_m(LAT, LON + 10 * STEP_DEG))


def sloped_pose(height_above_base=150.0, pitch=-55.0, yaw=90.0) -> VehicleState:
    return VehicleState(
        time_s=0.0,
        lat_deg=LAT,
        lon_deg=LON,
        alt_amsl_m=BASE_M + height_above_base,
        alt_rel_m=height_above_base,
        vel_ned_mps=(0.0, 0.0, 0.0),
        roll_deg=0.0,
        pitch_deg=0.0,
        yaw_deg=0.0,
        gimbal_pitch_deg=pitch,
        gimbal_yaw_deg=yaw,
        gimbal_frame=GimbalFrame.EARTH,
    )


def analytic_intersection(state: VehicleState, depression_deg: float, azimuth_deg: float):
    """Where the optical axis meets the plane, by root finding along the ray."""
    dep, az = math.radians(depression_deg), math.radians(azimuth_deg)
    ray = np.array([math.cos(dep) * math.cos(az), math.cos(dep) * math.sin(az), math.sin(dep)])

    def point(s):
        return pymap3d.ned2geodetic(*(s * ray), state.lat_deg, state.lon_deg, state.alt_amsl_m)

    def above_ground(s):
        lat, lon, alt = point(s)
        return alt - plane_m(lat, lon)

    s = brentq(above_ground, 1.0, 1000.0, xtol=1e-6)
    lat, lon, _ = point(s)
    return lat, lon, plane_m(lat, lon), s


def test_geotag_over_sloped_dem_lands_on_analytic_intersection(plane_dem):
    state = sloped_pose()
    tagger = Geotagger(CAMERA, GeotagConfig(dem_path=str(plane_dem)))
    fix = tagger.locate(CAMERA.width / 2, CAMERA.height / 2, state)
    lat, lon, alt, slant = analytic_intersection(state, 55.0, 90.0)
    assert fix is not None
    n, e, _ = pymap3d.geodetic2ned(fix.lat_deg, fix.lon_deg, alt, lat, lon, alt)
    assert math.hypot(n, e) < 0.1
    assert fix.alt_amsl_m == pytest.approx(alt, abs=0.1)
    assert fix.slant_range_m == pytest.approx(slant, abs=0.2)
    # The ground rises eastwards, so the fix is nearer than on the flat plane at home.
    flat = Geotagger(CAMERA).locate(CAMERA.width / 2, CAMERA.height / 2, state)
    assert fix.slant_range_m < flat.slant_range_m - 5.0


def test_explicit_terrain_overrides_dem_path(plane_dem):
    class Flat:
        def ground_amsl_m(self, lat_deg, lon_deg):
            return BASE_M - 50.0

    tagger = Geotagger(CAMERA, GeotagConfig(dem_path=str(plane_dem)), terrain=Flat())
    fix = tagger.locate(CAMERA.width / 2, CAMERA.height / 2, sloped_pose())
    assert fix.alt_amsl_m == pytest.approx(BASE_M - 50.0)


def test_ray_leaving_dem_coverage_is_rejected(plane_dem):
    # A shallow look lands about 800 m east, far outside the ~660 m wide DEM centred below.
    state = sloped_pose(height_above_base=400.0, pitch=-20.0)
    tagger = Geotagger(CAMERA, GeotagConfig(dem_path=str(plane_dem), max_range_m=5000.0))
    assert tagger.locate(CAMERA.width / 2, CAMERA.height / 2, state) is None
    assert (
        Geotagger(CAMERA, GeotagConfig(max_range_m=5000.0)).locate(CAMERA.width / 2, CAMERA.height / 2, state)
        is not None
    )


def test_missing_file_is_named(tmp_path):
    missing = tmp_path / "nowhere.tif"
    with pytest.raises(DemError, match="nowhere.tif"):
        Geotagger(CAMERA, GeotagConfig(dem_path=str(missing)))


def test_projected_crs_is_refused(tmp_path):
    path = write_dem(tmp_path / "utm.tif", np.zeros((4, 4)), 500000.0, 9960000.0, model_type=1)
    with pytest.raises(DemError, match=r"utm\.tif.*projected"):
        DemTerrain.from_geotiff(path)


def test_non_wgs84_datum_is_refused(tmp_path):
    path = write_dem(tmp_path / "nad27.tif", np.zeros((4, 4)), LON, LAT, geographic=4267)
    with pytest.raises(DemError, match=r"nad27\.tif.*WGS84"):
        DemTerrain.from_geotiff(path)


def test_plain_tiff_without_georeferencing_is_refused(tmp_path):
    path = tmp_path / "plain.tif"
    tifffile.imwrite(path, np.zeros((4, 4), dtype=np.float32))
    with pytest.raises(DemError, match=r"plain\.tif.*ModelPixelScaleTag"):
        DemTerrain.from_geotiff(path)
