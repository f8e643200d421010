"""WildLive mission layer: telemetry, geotagging, standoff safety and vehicle control."""

__version__ = "0.1.0"  # what `wildlive --version` reports when the package runs uninstalled
