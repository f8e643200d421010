name: nadir_survey
description: >
  A survey leg flown high and straight down: at 400 m above the ground a 4K
  frame spans 560 m, a zebra 14 px and an elephant about 25. Three zebra
  herds, elephants and giraffes, 74 animals in all, walk and graze below a
  drone that flies east at survey speed. The small end of the animal sizes
  the tracker must hold.
seed: 71
duration_s: 10.0
trajectory:
  kind: linear
  east_m: -15.0
  north_m: 0.0
  alt_rel_m: 400.0
  course_deg: 90.0
  speed_m_s: 3.0
  gimbal_pitch_deg: -90.0
  gimbal_yaw_deg: 0.0
herds:
  - species: zebra
    count: 30
    center_east_m: -120.0
    center_north_m: 40.0
    spread_m: 60.0
    heading_deg: 80.0
    behaviour: walk
    speed_m_s: 1.6
  - species: zebra
    count: 20
    center_east_m: 90.0
    center_north_m: -50.0
    spread_m: 45.0
    heading_deg: 200.0
    behaviour: graze
  - species: zebra
    count: 12
    center_east_m: 160.0
    center_north_m: 70.0
    spread_m: 30.0
    heading_deg: 300.0
    behaviour: walk
    speed_m_s: 2.2
  - species: elephant
    count: 7
    center_east_m: 20.0
    center_north_m: 90.0
    spread_m: 30.0
    heading_deg: 120.0
    behaviour: walk
    speed_m_s: 1.0
  - species: giraffe
    count: 5
    center_east_m: -30.0
    center_north_m: -90.0
    spread_m: 25.0
    heading_deg: 20.0
    behaviour: graze
