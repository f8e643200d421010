name: herd_crossing
description: >
  Eighteen plains zebras walk east across the view of a hovering drone looking
  straight down; the leaders leave the frame on the right.
seed: 11
duration_s: 10.0
trajectory:
  kind: hover
  east_m: 0.0
  north_m: 0.0
  alt_rel_m: 50.0
  yaw_deg: 0.0
  gimbal_pitch_deg: -90.0
herds:
  - species: zebra
    count: 18
    center_east_m: 8.0
    center_north_m: 2.0
    spread_m: 12.0
    heading_deg: 90.0
    behaviour: walk
    speed_m_s: 2.8
