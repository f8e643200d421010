# The closed-loop demo profile: find the herd near home and follow it for about a minute.
name: follow_herd
behaviour: follow
takeoff_alt_m: 70.0
transit:
  waypoints: []
  altitude_agl_m: 80.0
search:
  pattern: loiter
  centre: {north_m: 0.0, east_m: 0.0}
  altitude_agl_m: 90.0
  timeout_s: 60.0
follow:
  standoff_m: 140.0
  altitude_agl_m: 80.0
  duration_s: 60.0
battery_reserve_pct: 25.0
lost_herd_timeout_s: 10.0
max_duration_s: 300.0
geofence:
  - {north_m: -1000.0, east_m: -1000.0}
  - {north_m: 1000.0, east_m: -1000.0}
  - {north_m: 1000.0, east_m: 1000.0}
  - {north_m: -1000.0, east_m: 1000.0}
