name: approach_world
description: >
  The standoff case in closed loop: twelve zebras 170 m north of the take-off
  point walk straight at it at 2.5 m/s, so a drone observing from its station
  must be pushed back by the SafetyGovernor. The trajectory is unused in
  closed loop.
seed: 37
duration_s: 60.0
camera:
  width: 1920
  height: 1080
  hfov_deg: 30.0
  fps: 5.0
trajectory:
  kind: hover
  alt_rel_m: 80.0
herds:
  - species: zebra
    count: 12
    center_east_m: 0.0
    center_north_m: 170.0
    spread_m: 8.0
    behaviour: walk
    speed_m_s: 2.5
    goal_east_m: 0.0
    goal_north_m: -400.0
