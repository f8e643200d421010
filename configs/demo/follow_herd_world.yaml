name: follow_herd_world
description: >
  The world of `wildlive demo`: fourteen zebras 200 m north of the take-off
  point walk slowly east. The drone takes off, finds them with the camera
  looking north and follows them at the profile's standoff. The trajectory is
  unused in closed loop: the simulated vehicle flies the camera. The zebras
  stand in real appearance in a loose herd, about 8 m apart (a 32 m spread).
  Packed 4 m apart (16 m), the oblique view overlaps most of them and two are
  never separated by the detector: identities there are still short of the
  demo's limits (live: IDF1 0.72, 21 exported animals for 14).
seed: 7
duration_s: 120.0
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
    count: 14
    center_east_m: 0.0
    center_north_m: 200.0
    spread_m: 32.0
    heading_deg: 90.0
    behaviour: walk
    speed_m_s: 0.8
