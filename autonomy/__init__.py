"""WildLive mission layer: telemetry, geotagging, standoff safety and vehicle control."""
