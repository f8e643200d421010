# Fly to a known herd area, hold a station 150 m from the herd at 80 m AGL, come home.
name: observe
behaviour: observe
takeoff_alt_m: 70.0
transit:
  waypoints:
    - {north_m: 300.0, east_m: 0.0}
  altitude_agl_m: 80.0
search:
  pattern: loiter
  centre: {north_m: 300.0, east_m: 0.0}
  altitude_agl_m: 100.0
  timeout_s: 180.0
observe:
  standoff_m: 150.0
  altitude_agl_m: 80.0
  duration_s: 300.0
battery_reserve_pct: 30.0
lost_herd_timeout_s: 20.0
max_duration_s: 900.0
geofence:
  - {north_m: -500.0, east_m: -800.0}
  - {north_m: 1200.0, east_m: -800.0}
  - {north_m: 1200.0, east_m: 800.0}
  - {north_m: -500.0, east_m: 800.0}
