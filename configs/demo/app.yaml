# Configuration of `wildlive demo`: the closed loop on one machine (simulated PX4, rendered world).
# Perception is detector.model, the default shared COCO model (sim-gt only with --model sim-gt or without it).
# Only the keys that differ from configs/default.yaml are given.
camera:
  # HD with a 15-degree zoom lens: at the 100-150 m standoff a zebra spans 60-100 px, the size at which the
  # shared COCO models find the rendered animals (at 30 degrees, 38 px: yolox-nano confirmed 0 of 14).
  width: 1920
  height: 1080
  hfov_deg: 15.0
  fps: 5.0
tracker:
  windows_per_frame: 2
  # Distant animals are small: take points close to the mask edge, accept small boxes.
  point_mask_erosion_px: 1
  new_track_min_area: 40.0
pipeline:
  # The camera gives a frame every 200 ms and a detection job takes about 120: detect on every frame.
  min_frames_per_detection: 1
geotag:
  gimbal_stabilized: true
app:
  auto_arm: true
  control_rate_hz: 10.0
  # Simulated animals are flat silhouettes at their back height (zebra 1.3 m).
  geotag_height_m: 1.3
  max_animal_speed_mps: 6.0
  search_gimbal_pitch_deg: -25.0
  connect_timeout_s: 10.0
