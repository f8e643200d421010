# Circle the herd clockwise at 160 m radius and 90 m AGL, at the elephant-protocol speed of 2 m/s.
name: orbit
behaviour: orbit
takeoff_alt_m: 70.0
transit:
  waypoints:
    - {north_m: 200.0, east_m: 200.0}
  altitude_agl_m: 90.0
search:
  pattern: loiter
  centre: {north_m: 200.0, east_m: 200.0}
  altitude_agl_m: 100.0
  timeout_s: 180.0
orbit:
  radius_m: 160.0
  altitude_agl_m: 90.0
  speed_mps: 2.0
  clockwise: true
  duration_s: 300.0
battery_reserve_pct: 30.0
max_duration_s: 900.0
geofence:
  - {north_m: -800.0, east_m: -800.0}
  - {north_m: 1200.0, east_m: -800.0}
  - {north_m: 1200.0, east_m: 1200.0}
  - {north_m: -800.0, east_m: 1200.0}
