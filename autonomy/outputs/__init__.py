"""The per-run output folder: tracks, geotags, events, summary, manifest and logs."""
