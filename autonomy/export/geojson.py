"""GeoJSON export: the confident animals of a run, one Point Feature each."""

from __future__ import annotations

from autonomy.export.sightings import RunRecord
from autonomy.outputs.geojson import feature_collection
from autonomy.outputs.manifest import utc_iso


def run_geojson(run: RunRecord, geoid_separation_m: float) -> dict:
    collection = feature_collection((animal.track for animal in run.animals), geoid_separation_m, run_id=run.run_id)
    recorded = {animal.track.track_id: utc_iso(animal.recorded_at) for animal in run.animals}
    for feature in collection["features"]:
        feature["properties"]["recorded_at"] = recorded[feature["id"]]
    return collection
