camera:  # camera intrinsics
  width: 3840  # image width in pixels
  height: 2160  # image height in pixels
  hfov_deg: 70.0  # horizontal field of view in degrees
  distortion: [0.0, 0.0, 0.0, 0.0, 0.0]  # OpenCV distortion k1, k2, p1, p2, k3
  fps: 30.0  # frame rate in frames per second
detector:  # object detector
  model: ''  # path to the ONNX model; empty means none configured
  slice_size: 640  # sliced-inference tile size in pixels
  slice_overlap: 0.2  # overlap ratio between tiles
  full_frame_pass: false  # also run one letterboxed pass on the whole frame
  score_threshold: 0.25  # minimum detection score
  nms_iou: 0.5  # IoU for class-aware NMS
  class_filter: [20, 22, 23]  # COCO class ids kept (elephant, zebra, giraffe); empty keeps all
  threads: 1  # onnxruntime intra-op threads
tracker:  # WildLive tracker
  points_per_track: 5  # Harris corners per animal (N)
  lk_max_level: 5  # pyramidal LK maximum level
  lk_window: 21  # LK window size in pixels
  windows_per_frame: 1  # re-detection windows per frame (24 = full 4K frame)
  window_size: 640  # re-detection window size in pixels
