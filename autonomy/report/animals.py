"""The table of confirmed animals: what an operator writes in the field book."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np

from autonomy.report.run_record import RunRecord


@dataclass(frozen=True)
class AnimalRow:
    track_id: int
    species: str
    first_seen_s: float
    last_seen_s: float
    last_north_m: float
    last_east_m: float
    last_lat_lon: tuple[float, float] | None
    last_error_m: float
    geotags: int


def confirmed_animals(record: RunRecord) -> list[AnimalRow]:
    """One row per track that was ever confident, in id order; species is the one most often given."""
    tags = record.geotags
    rows = []
    for track_id in tags.confirmed_ids():
        index = np.flatnonzero(tags.track_id == track_id)
        last = index[-1]
        lat_lon = None
        if record.home is not None:
            lat, lon, _ = record.home.to_geodetic(float(tags.north_m[last]), float(tags.east_m[last]), 0.0)
            lat_lon = (lat, lon)
        rows.append(
            AnimalRow(
                track_id=track_id,
                species=Counter(tags.species[k] for k in index).most_common(1)[0][0],
                first_seen_s=float(tags.time_s[index[0]]),
                last_seen_s=float(tags.time_s[last]),
                last_north_m=float(tags.north_m[last]),
                last_east_m=float(tags.east_m[last]),
                last_lat_lon=lat_lon,
                last_error_m=float(tags.error_m[last]),
                geotags=len(index),
            )
        )
    return rows
