"""Ground height from a DEM GeoTIFF on a geographic (WGS84 lat/lon) grid.

The file is read with the pure-Python ``tifffile`` package; its georeferencing
comes from the GeoTIFF tags ModelPixelScale (33550), ModelTiepoint (33922) and
the GeoKey directory (34735). Only north-up geographic WGS84 grids are accepted:
a projected or otherwise unsupported CRS is refused with an error naming the
file, because silently reading metres as degrees would misplace every fix.

Heights are sampled bilinearly between pixel centres. Cells equal to the
GDAL nodata value (tag 42113) are NaN, and so is any point outside the raster:
the geotagger then rejects that ray rather than guessing a ground height.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import tifffile

_TAG_PIXEL_SCALE = 33550
_TAG_TIEPOINT = 33922
_TAG_GEOKEYS = 34735
_TAG_NODATA = 42113

_KEY_MODEL_TYPE = 1024
_KEY_RASTER_TYPE = 1025
_KEY_GEOGRAPHIC_TYPE = 2048
_MODEL_GEOGRAPHIC = 2
_RASTER_PIXEL_IS_POINT = 2
_EPSG_WGS84 = 4326


class DemError(ValueError):
    """A DEM file that cannot be used; the message names the file."""


@dataclass(frozen=True)
class DemTerrain:
    """Elevation grid (metres AMSL) whose pixel centre (row 0, col 0) is at (lat0, lon0).

    Rows go south by ``lat_step_deg``, columns east by ``lon_step_deg``.
    """

    heights_m: np.ndarray
    lat0_deg: float
    lon0_deg: float
    lat_step_deg: float
    lon_step_deg: float

    def __post_init__(self) -> None:
        if self.heights_m.ndim != 2 or min(self.heights_m.shape) < 2:
            raise ValueError(f"heights_m must be a 2-D grid of at least 2x2, got shape {self.heights_m.shape}")
        if not (self.lat_step_deg > 0.0 and self.lon_step_deg > 0.0):
            raise ValueError(f"grid steps must be positive, got lat {self.lat_step_deg} and lon {self.lon_step_deg}")

    @classmethod
    def from_geotiff(cls, path: str | Path) -> "DemTerrain":
        """Load the first band of a geographic WGS84 GeoTIFF DEM."""
        path = Path(path)
        if not path.is_file():
            raise DemError(f"{path}: DEM file not found")
        try:
            with tifffile.TiffFile(path) as tif:
                page = tif.pages[0]
                tags = {tag.code: tag.value for tag in page.tags.values()}
                data = page.asarray()
                if page.samplesperpixel > 1:
                    data = data[0] if page.planarconfig == tifffile.PLANARCONFIG.SEPARATE else data[..., 0]
        except (tifffile.TiffFileError, OSError, ValueError) as exc:
            raise DemError(f"{path}: not a readable TIFF ({exc})") from exc
        for code, name in (
            (_TAG_PIXEL_SCALE, "ModelPixelScaleTag"),
            (_TAG_TIEPOINT, "ModelTiepointTag"),
            (_TAG_GEOKEYS, "GeoKeyDirectoryTag"),
        ):
            if code not in tags:
                raise DemError(f"{path}: missing GeoTIFF {name} ({code}); is it georeferenced?")
        keys = _geokeys(path, tags[_TAG_GEOKEYS])
        model = keys.get(_KEY_MODEL_TYPE)
        if model != _MODEL_GEOGRAPHIC:
            raise DemError(
                f"{path}: only geographic lat/lon DEMs are supported, but GTModelTypeGeoKey is {model}"
                " (1 = projected); reproject it to EPSG:4326"
            )
        datum = keys.get(_KEY_GEOGRAPHIC_TYPE)
        if datum != _EPSG_WGS84:
            raise DemError(f"{path}: geographic CRS must be WGS84 (EPSG:4326), got GeographicTypeGeoKey {datum}")
        heights = _elevation_band(path, data, tags.get(_TAG_NODATA))
        scale_x, scale_y = (float(v) for v in tuple(tags[_TAG_PIXEL_SCALE])[:2])
        tie = tuple(float(v) for v in tags[_TAG_TIEPOINT])
        if len(tie) != 6:
            raise DemError(f"{path}: expected one ModelTiepoint (6 values), got {len(tie)} values")
        if not (scale_x > 0.0 and scale_y > 0.0):
            raise DemError(f"{path}: ModelPixelScale must be positive, got ({scale_x}, {scale_y})")
        col, row, _, lon, lat, _ = tie
        # PixelIsArea (the default) ties the pixel's corner; its centre is half a pixel in.
        centre = 0.0 if keys.get(_KEY_RASTER_TYPE) == _RASTER_PIXEL_IS_POINT else 0.5
        return cls(
            heights_m=heights,
            lat0_deg=lat + (row - centre) * scale_y,
            lon0_deg=lon - (col - centre) * scale_x,
            lat_step_deg=scale_y,
            lon_step_deg=scale_x,
        )

    def ground_amsl_m(self, lat_deg: float, lon_deg: float) -> float:
        """Bilinear height at (lat, lon); NaN outside the grid or next to nodata cells."""
        rows, cols = self.heights_m.shape
        r = (self.lat0_deg - lat_deg) / self.lat_step_deg
        c = (lon_deg - self.lon0_deg) / self.lon_step_deg
        # The slack keeps points exactly on the edge pixel centres inside despite rounding.
        slack = 1e-9
        if not (-slack <= r <= rows - 1 + slack and -slack <= c <= cols - 1 + slack):
            return math.nan
        r = min(max(r, 0.0), rows - 1.0)
        c = min(max(c, 0.0), cols - 1.0)
        r0 = min(int(r), rows - 2)
        c0 = min(int(c), cols - 2)
        fr, fc = r - r0, c - c0
        cell = self.heights_m[r0 : r0 + 2, c0 : c0 + 2]
        top = cell[0, 0] * (1.0 - fc) + cell[0, 1] * fc
        bottom = cell[1, 0] * (1.0 - fc) + cell[1, 1] * fc
        return float(top * (1.0 - fr) + bottom * fr)


def _geokeys(path: Path, directory) -> dict[int, int]:
    values = [int(v) for v in directory]
    if len(values) < 4 or len(values) < 4 * (values[3] + 1):
        raise DemError(f"{path}: malformed GeoKeyDirectoryTag ({len(values)} values)")
    keys = {}
    for i in range(values[3]):
        key_id, location, _, value = values[4 * (i + 1) : 4 * (i + 2)]
        # Location 0 means the value is stored inline; the keys read here are all inline shorts.
        if location == 0:
            keys[key_id] = value
    return keys


def _elevation_band(path: Path, data: np.ndarray, nodata) -> np.ndarray:
    if data.ndim != 2:
        raise DemError(f"{path}: expected a 2-D elevation raster, got shape {data.shape}")
    heights = data.astype(np.float64)
    if nodata is not None:
        try:
            value = float(str(nodata).strip("\x00 "))
        except ValueError as exc:
            raise DemError(f"{path}: unreadable GDAL nodata value {nodata!r}") from exc
        heights[heights == value] = math.nan
    return heights
