# Sweep a 1.2 km x 0.8 km block at 110 m AGL until a herd of at least three is found, then observe it.
name: survey_then_observe
behaviour: observe
takeoff_alt_m: 80.0
transit:
  waypoints:
    - {north_m: 0.0, east_m: 400.0}
  altitude_agl_m: 100.0
search:
  pattern: lawnmower
  centre: {north_m: 600.0, east_m: 400.0}
  width_m: 800.0
  length_m: 1200.0
  spacing_m: 200.0
  heading_deg: 0.0
  altitude_agl_m: 110.0
  timeout_s: 900.0
  min_confident_tracks: 3
observe:
  standoff_m: 180.0
  altitude_agl_m: 90.0
  duration_s: 240.0
battery_reserve_pct: 30.0
lost_herd_timeout_s: 30.0
max_duration_s: 1800.0
geofence:
  - {north_m: -300.0, east_m: -300.0}
  - {north_m: 1500.0, east_m: -300.0}
  - {north_m: 1500.0, east_m: 1100.0}
  - {north_m: -300.0, east_m: 1100.0}
