name: mixed_species
description: >
  Zebras walk through a group of grazing giraffes and elephants beside a slow
  oblique linear pass, so animals overlap and occlude one another.
seed: 23
duration_s: 10.0
trajectory:
  kind: linear
  east_m: -8.0
  north_m: -45.0
  alt_rel_m: 55.0
  course_deg: 90.0
  speed_m_s: 2.0
  gimbal_pitch_deg: -60.0
  gimbal_yaw_deg: 0.0
herds:
  - species: zebra
    count: 12
    center_east_m: -10.0
    center_north_m: -6.0
    spread_m: 9.0
    heading_deg: 70.0
    behaviour: walk
    speed_m_s: 1.8
  - species: giraffe
    count: 4
    center_east_m: 2.0
    center_north_m: -2.0
    spread_m: 7.0
    heading_deg: 250.0
    behaviour: graze
  - species: elephant
    count: 5
    center_east_m: 10.0
    center_north_m: -9.0
    spread_m: 9.0
    heading_deg: 290.0
    behaviour: walk
    speed_m_s: 0.9
