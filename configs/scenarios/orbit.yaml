name: orbit
description: >
  The drone orbits a grazing mixed herd at 12 deg/s with the gimbal aimed at
  the orbit centre: strong image rotation and parallax between the animals'
  backs and the ground.
seed: 53
duration_s: 10.0
trajectory:
  kind: orbit
  center_east_m: 0.0
  center_north_m: 0.0
  radius_m: 35.0
  alt_rel_m: 40.0
  rate_deg_s: 12.0
  start_bearing_deg: 200.0
herds:
  - species: zebra
    count: 10
    center_east_m: 0.0
    center_north_m: 0.0
    spread_m: 9.0
    behaviour: graze
  - species: giraffe
    count: 2
    center_east_m: 6.0
    center_north_m: 5.0
    spread_m: 4.0
    behaviour: graze
