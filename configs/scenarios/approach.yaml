name: approach
description: >
  A herd of zebras walks towards the point under a hovering drone and starts
  grazing when it gets there: the standoff case.
seed: 37
duration_s: 12.0
trajectory:
  kind: hover
  east_m: 0.0
  north_m: 0.0
  alt_rel_m: 45.0
  yaw_deg: 200.0
  gimbal_pitch_deg: -70.0
herds:
  - species: zebra
    count: 14
    center_east_m: -6.0
    center_north_m: -24.0
    spread_m: 8.0
    behaviour: walk
    speed_m_s: 2.5
    goal_east_m: 0.0
    goal_north_m: 0.0
