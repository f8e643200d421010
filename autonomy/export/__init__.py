"""Exports of a run to the tools field teams use: GeoJSON, KML, CoT (TAK) and EarthRanger."""
