# `wildlive run --config configs/onboard.yaml`: the service on the companion computer.
# Keys not given here take their defaults (see configs/default.yaml, which lists and explains them all).
camera:
  # Set these to YOUR camera: the geotags are only as good as the intrinsics.
  width: 3840
  height: 2160
  hfov_deg: 70.0
  distortion: [0.0, 0.0, 0.0, 0.0, 0.0]
  fps: 30.0
detector:
  # An Ultralytics YOLO segmentation model exported to ONNX (see README, "Run it on your own footage and drone").
  model: models/yolo11n-seg.onnx
  # Tried in order; the first one onnxruntime offers is used (TensorRT/CUDA on a Jetson, else the CPU).
  providers: [TensorrtExecutionProvider, CUDAExecutionProvider, CPUExecutionProvider]
  threads: 4
tracker:
  windows_per_frame: 2
app:
  # Camera: a device index ("0"), a video file, a folder of images or an rtsp:// URL.
  source: "0"
  # PX4: the companion link, e.g. udpin://0.0.0.0:14540 (mavlink-router / SITL) or serial:///dev/ttyACM0:57600.
  # ArduPilot: serial:///dev/ttyAMA0:921600 or udpin://0.0.0.0:14550.
  mavlink_url: udpin://0.0.0.0:14540
  profile: configs/missions/follow_herd.yaml
  run_dir: runs
  # Never arm from the companion computer on a real aircraft: the pilot arms, the app then takes offboard.
  auto_arm: false
  geotag_height_m: 1.0
failsafe:
  perception_stall_s: 1.0
  telemetry_stale_s: 1.0
  resume_after_link_loss: true
