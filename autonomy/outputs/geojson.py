"""RFC 7946 GeoJSON of geotagged animals.

RFC 7946 section 4 defines a position's third element as the height above
the WGS84 ellipsoid, so the coordinates carry ``alt_amsl_m + N`` (the geoid
separation) while the properties keep the mean-sea-level altitude as
``alt_msl_m``; both datums are stated in the collection.
"""

from __future__ import annotations

from collections.abc import Iterable

from autonomy.outputs.jsonable import to_jsonable
from autonomy.outputs.layout import ALTITUDE_DATUM_HAE, ALTITUDE_DATUM_MSL
from autonomy.types import GeoTrack


def track_feature(track: GeoTrack, geoid_separation_m: float) -> dict:
    """A Point Feature at the track's latest position."""
    hae = track.alt_amsl_m + geoid_separation_m
    return {
        "type": "Feature",
        "id": track.track_id,
        "geometry": {"type": "Point", "coordinates": [track.lon_deg, track.lat_deg, hae]},
        "properties": to_jsonable(
            {
                "track_id": track.track_id,
                "species": track.species,
                "confident": track.confident,
                "error_m": track.error_m,
                "first_seen_s": track.first_seen_s,
                "last_seen_s": track.last_seen_s,
                "speed_mps": track.ground_speed_mps,
                "course_deg": track.course_deg,
                "alt_msl_m": track.alt_amsl_m,
                "alt_hae_m": hae,
                "altitude_datum": ALTITUDE_DATUM_HAE,
            }
        ),
    }


def feature_collection(tracks: Iterable[GeoTrack], geoid_separation_m: float, **metadata: object) -> dict:
    """A FeatureCollection, one Feature per track in track-id order.

    ``metadata`` becomes foreign members of the collection (allowed by RFC 7946
    section 6.1), e.g. the run id.
    """
    ordered = sorted(tracks, key=lambda t: t.track_id)
    return {
        "type": "FeatureCollection",
        "altitude_datum": ALTITUDE_DATUM_HAE,
        "alt_msl_datum": ALTITUDE_DATUM_MSL,
        "geoid_separation_m": geoid_separation_m,
        **to_jsonable(metadata),
        "features": [track_feature(t, geoid_separation_m) for t in ordered],
    }
