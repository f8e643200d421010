camera:  # camera intrinsics
  width: 3840  # image width in pixels
  height: 2160  # image height in pixels
  hfov_deg: 70.0  # horizontal field of view in degrees
  distortion: [0.0, 0.0, 0.0, 0.0, 0.0]  # OpenCV distortion k1, k2, p1, p2, k3
  fps: 30.0  # frame rate in frames per second
  mount: gimbal  # gimbal: oriented by the gimbal's attitude; fixed: rigid on the body
  mount_pitch_deg: -90.0  # fixed mount: pitch relative to the body (-90 = straight down)
  mount_yaw_deg: 0.0  # fixed mount: yaw relative to the nose, clockwise
detector:  # object detector
  model: ../shared/models/yolox-nano-416.onnx  # path to the ONNX model; empty means none configured. The default is the shared COCO model beside the project (as seen from its root): of the shared models the best on the real 4K zebra frames (recall 0.92) and the fastest on CPU
  family: auto  # output layout: auto, ultralytics-detect, ultralytics-segment or yolox
  slice_size: 640  # sliced-inference tile size in pixels
  slice_overlap: 0.2  # overlap ratio between tiles
  full_frame_pass: false  # also run one letterboxed pass on the whole frame
  score_threshold: 0.25  # minimum detection score
  nms_iou: 0.5  # IoU for class-aware NMS
  merge_ios: 0.5  # a view cut by a slice border is merged with another slice's view of the same animal when their parts inside both slices overlap by this intersection over the smaller part
  refine_native: true  # sliced scans look again at each detection in a window of the model's input size centred on it, and take that view's box where it is tighter (on the 21 real frames, yolox-nano-416: recall 0.908 to 0.919, precision 0.965 to 0.992, frame 20 11 to 12 of 13 zebras; yolov8n-seg-320: precision 0.943 to 0.965; yolo11n-320: recall 0.864 to 0.857); no effect when slices are no larger than the input
  refine_min_iou: 0.3  # a native-scale view replaces a sliced detection's box when their IoU is at least this (the shadow a shrunk slice takes in leaves the whole-animal box at IoU 0.4 with it)
  class_filter: [20, 22, 23]  # COCO class ids kept (elephant, zebra, giraffe); empty keeps all
  edge_margin: 2.0  # model-input pixels from an inner window side within which a box is at_window_edge (a window shrunk to the input by half has twice this margin in frame pixels)
  max_batch: 8  # most windows per inference call on dynamic-batch models
  threads: 1  # onnxruntime intra-op threads
  concurrent_runs: 2  # inference calls run at once when one request has several (a sliced scan); each uses `threads` threads, so 2 x 1 thread puts a 4K scan on two cores without slowing single windows (4K: 490 ms against 584 with 2 intra-op threads and 906 with one)
  providers: [TensorrtExecutionProvider, CUDAExecutionProvider, CPUExecutionProvider]  # onnxruntime execution providers tried in order
tracker:  # WildLive tracker
  points_per_track: 5  # Harris corners per animal (N)
  point_mask_erosion_px: 5  # points are taken inside the mask eroded by this many pixels, or by a quarter of the animal's width where that is less (1 px on a zebra 5 px wide)
  harris_block_size: 3  # Harris neighbourhood size in pixels
  harris_k: 0.04  # Harris detector free parameter k
  harris_quality: 0.01  # minimum corner response as a fraction of the strongest in the mask
  point_min_distance_px: 3.0  # minimum spacing between the points of one animal
  lk_max_level: 5  # pyramidal LK maximum level
  lk_window: 21  # LK window size in pixels; with lk_fit_levels an animal narrower than it gets a window across it plus a pixel each side (7 px for a zebra 5 px wide), as a window of mostly ground holds the points still
  lk_max_iterations: 10  # LK iterations per pyramid level; started from the motion prior LK needs few, and more let it wander along the stripes (synthetic herd, 4K and HD: MOTA and IDF1 no lower than at 30)
  lk_epsilon: 0.01  # LK convergence threshold in pixels
  lk_fb_max_error_px: 1.0  # reject a point whose forward-backward LK error exceeds this
  lk_fit_levels: true  # use only pyramid levels at which the LK window still fits inside the animal, and shrink the window to an animal narrower than it (false: lk_window and lk_max_level for every animal, as in the paper)
  motion_init_search_px: 24  # a new tracklet's first motion is found by matching its masked appearance this far (0 = off)
  lk_max_deviation_px: 4.0  # reject a point whose motion differs from its animal's median motion by more
  lk_motion_prior: true  # start LK from each animal's last motion instead of zero
  velocity_gain_frames: 8.0  # a trusted re-detection d frames after the last corrects the motion prior by d/(d + this) of its miss
  velocity_lk_weight: 0.5  # weight of each frame's LK median motion in the motion prior (0 = detections only) for an animal at least twice lk_window wide, falling to 0 at lk_window wide and below: a window fitted to a small animal measures the ground at its edges (sim-gt detections, nadir scene, 4-18 px wide: MOTA 0.849 to 0.899 at 1 window; herd_crossing 4K unchanged, HD 20 px wide 0.900 to 0.931 synchronous; the real clip's zebras, wider than 42 px, unchanged)
  lk_use_crops: true  # run LK on crops around the tracks instead of the whole frame
  lk_crop_margin_px: 128  # crop margin around a track's points; bounds the motion LK can follow
  max_coast_frames: 20  # frames a tracklet whose points LK lost all at once moves on its motion prior, waiting for a re-detection to give it new points (0 = it ends at once)
  coast_velocity_decay: 0.8  # a coasting tracklet's own motion shrinks by this factor every frame: an animal LK loses has as often stopped (a walker that turns to graze) as walked on, and a prediction that walks on leaves it behind
  camera_motion: true  # start LK (and coast) from where the ground under each point moved between the frames, found on the whole image, plus the animal's own motion over the ground; false starts from the animal's last image motion, which a camera that turns between frames (a gimbal step of 4 degrees: 250 px at HD) leaves behind
  camera_motion_width_px: 480  # the camera's motion is found on copies of the frames shrunk to this width
  camera_motion_corners: 100  # corners followed across the shrunk frames to fit the camera's motion
  camera_motion_fit_px: 1.0  # a corner whose forward-backward LK error or homography residual exceeds this (shrunk-frame pixels) is left out of the camera's motion
  camera_motion_min_inliers: 20  # fewest corners that must agree on the camera's motion for it to be used
  camera_motion_min_px: 2.0  # a camera motion that moves no part of the frame this far is taken as none: the animals' own motion prior follows a camera that slow, and the fit's sub-pixel errors would cost more than they gain
  camera_motion_cut_response: 0.1  # a frame whose corners cannot be followed and whose phase-correlation peak against the frame before is below this shares no ground with it (a cut, glare, a turn past the field of view): every tracklet coasts (static ground gives about 1, real drone video 0.95, frames 20 degrees of gimbal apart 0.03)
  box_rotation: true  # turn a tracklet's box with its points' rotation since the anchor, using the mask's oriented rectangle (a turning animal changes its box's shape); false moves the box only, as in the paper
  box_rotation_min_spread_px: 8.0  # points closer than this (RMS distance from their centroid) give no rotation: its angle would be noise
  windows_per_frame: null  # re-detection windows per frame, on average (24 = full 4K frame): a detection job standing for several frames carries theirs; empty: 0.5 for frames from HD's pixels up to below 4K's, 1 otherwise (see perception.tracker.windows.default_windows_per_frame)
  window_size: 640  # re-detection window size in pixels
  border_slots: 2  # border windows in each round-robin cycle of the scheduler
  track_slots: 2  # track-centred windows in each round-robin cycle of the scheduler
  interior_slots: 1  # interior windows in each round-robin cycle of the scheduler
  unconfirmed_probe_boost: 4.0  # unconfirmed tracklets wait this many times less for a track window
  single_sighting_probe_boost: 2.0  # confident tracklets seen only once (a strong false positive confirms itself) wait this many times less for a track window
  probe_min_coverage: 0.5  # a track counts as probed when this fraction of its box lies in a window
  reinit_interval: 0  # re-run the full-frame sliced scan every this many frames (0 = only frame 1)
  min_poa: 0.5  # minimum point-over-area for a track-detection match
  iou_weight: 0.5  # match score is PoA + this weight x IoU
  min_detection_score: 0.3  # c_min: a detection adds (score - c_min) to its tracklet's confidence
  probe_penalty: 0.25  # confidence lost when a tracklet's region is probed and it is not found
  confirm_score: 0.25  # theta_confirm: a tracklet is confident once its score reaches this
  end_score: -0.3  # theta_end: a tracklet ends when its score drops below this
  score_cap: 1.2  # upper bound of the confidence score, so lost animals end in bounded time
  new_track_min_score: 0.2  # an unmatched detection starts a tracklet from this confidence
  new_track_min_area: 16.0  # an unmatched detection starts a tracklet from this box area (px^2): 4 x 4 px, as a zebra seen straight down from 400 m at 4K is 5 x 15 px; false detections end through the score, not their size
  new_track_max_overlap: 0.5  # a new box overlapping a track's box by more than this (intersection over the smaller box) sees that animal; when the track has its own whole detection in the same window, only the new box's share inside the track's box counts (a neighbour in tight file)
  new_track_max_containment: 0.9  # a new box that takes in this much of a track's box sees that animal, even when the track has its own detection in the same window (a loose box over it and the ground beside; a neighbour in tight file overlaps the track's box only in part)
  shared_detection_no_refresh: true  # a detection holding the points of two or more tracks (one box over animals in tight file) sights the track it matches but does not reset its box, shape or points
  slid_min_iou: 0.3  # a track and a whole detection that point-over-area leaves unmatched are matched when their boxes overlap by this IoU (1 = PoA alone, as in the paper)
  slid_max_distance: 1.0  # a track and a whole detection that neither point-over-area nor slid_min_iou match are matched when their centres are at most this many of the track box's mean sides apart and their areas within a factor of two (0 = off): a small animal walks out from under a track drifting with the ground (rendered nadir survey, 4-18 px wide, boxes alone, 120 frames, 3 seeds: MOTA 0.923 / 0.910 / 0.886 to 0.946 / 0.927 / 0.912; the real clip unchanged for every model)
  slid_min_inside: 0.5  # a track and a whole detection that neither point-over-area, slid_min_iou nor slid_max_distance match are matched when the smaller of their boxes lies inside the other by more than this (intersection over the smaller box; 1 = off): a small animal that turned has a box of another shape inside its track's, which above new_track_max_overlap may not start a track either (rendered nadir survey from boxes alone, 120 frames, seed 2: MOTA 0.912 to 0.929, id switches 7 to 3; the real clip unchanged for every model)
  reid_frames: 25  # a confirmed tracklet that ends is remembered this many frames, its box carried by the camera's motion and its own, and a new detection over that prediction takes its id back (0 = every new detection starts a new id)
  reid_max_distance: 1.0  # a new detection takes a lost track's id when their centres are at most this many mean box sides apart and their areas within a factor of two
  cut_sighting_windows: true  # an animal seen only cut by a re-detection window's edge, outside every track, gets a window centred on it next time, beside the scheduled ones, so that it is seen whole and starts a tracklet (a grid boundary may cut it in every grid window)
  point_outside_probes: 2  # M: a point outside its own mask for this many matches in a row is dropped
  max_detection_lag_frames: 8  # detections may be applied this many frames after the frame they were computed on (threaded pipeline)
  blank_frame_std: 1.0  # a frame whose grey-level spread is below this is skipped as blank
pipeline:  # camera-rate decode, detect and track pipeline (the onboard app and wildlive track)
  threaded: true  # decode, detection and tracking in their own threads (false: one loop, detection inline)
  deterministic: true  # threaded: detect on every detect_every_frames-th frame and apply each result exactly detection_lag_frames later, so tracks do not depend on machine load (free-running, on a loaded CI machine, fell 0.011 MOTA below --sync on the real clip); false: detect whenever the detector is free, apply when ready
  detection_lag_frames: 0  # deterministic mode: frames between a detection's frame and the frame it is applied on (0: LK runs beside the detector, and the frame waits for it: 4K 22.3 against 22.8 fps at 1, HD 39.8 against 40.8; the rendered nadir survey over 120 frames, 3 seeds, MOTA 0.927 / 0.927 / 0.896 against 0.885 / 0.883 / 0.882 at 1; oblique_herd HD with the real model the other way, 0.772 against 0.812)
  detect_every_frames: null  # deterministic mode: detect on every n-th frame, each job carrying the windows of the n frames; a frame planned no windows sends no job and is applied empty. Empty: every 1/rate-th frame where that is a whole number above 1 (HD's half window: every other frame), every frame otherwise, so the tracks are the synchronous loop's at any rate (4K side by side 21.5 fps against 20.1 for a job every other frame with two windows; the rendered nadir survey at one window, MOTA 0.936 against 0.933, over 120 frames and 3 seeds 0.924 / 0.934 / 0.922 against 0.927 / 0.927 / 0.896)
  max_frames_per_detection: 2  # free-running: wait for the detector once its job is this many frames old; 1 detects every frame and applies it on its own frame before the next is planned, with decoding and LK beside detection; 2 with min_frames_per_detection 2 detects on every other frame (3 let HD fall to one in 2.9)
  min_frames_per_detection: 2  # free-running: start a detection job at most every this many frames, even when the detector is idle, leaving the cores to decoding and LK in between (1 = whenever idle; with 3 decoder threads, 2 gave 4K 28 fps against 27 at 1 here, and on the real clip the same MOTA and IDF1 within 0.01 as --sync)
  decode_thread: false  # threaded: decode in a thread of its own (false: in the tracking thread, beside the decoder's own threads)
  prefetch_frames: 1  # decoded frames buffered ahead of tracking
  decoder_threads: 3  # video decoder frame threads (0 = PyAV's default); 3 keeps the 2 cores busy while the tracking thread waits (4K: 27 fps against 24 with 2)
outputs:  # per-run output folder and logs
  flush_interval_s: 0.5  # append files are flushed and fsync'd at least this often (a crash loses at most this much)
  geoid_separation_m: -15.0  # geoid height N (EGM96 above the WGS84 ellipsoid) at the mission area, so h = H_msl + N; -15 approximates Ol Pejeta, Kenya: set it for your area
  log_max_bytes: 10000000  # a JSON-lines log file rotates when it would exceed this size
  log_backup_count: 5  # rotated log files kept beside the current one
export:  # exports to TAK (CoT) and EarthRanger
  cot:  # Cursor on Target for TAK
    type: a-u-G  # CoT event type of an animal (a-u-G: unknown ground track)
    stale_s: 60.0  # a CoT event goes stale this long after it was generated
    le_m: 9999999.0  # CoT vertical error (le); 9999999 is CoT's 'unknown', the ground altitude has no error estimate
    uid_prefix: wildlive  # prefix of the stable per-animal CoT uid
    udp_host: 127.0.0.1  # live CoT is sent to this UDP host (loopback by default)
    udp_port: 6969  # live CoT UDP port
    live: false  # publish CoT over UDP during a mission
    live_interval_s: 1.0  # seconds between live CoT updates of one animal
  earthranger:  # EarthRanger generic sensor uploads
    url: ''  # EarthRanger site (http or https, no query), e.g. https://yoursite.pamdas.org; empty means none configured
    provider_key: wildlive  # generic sensor provider key of the /sensors/generic/{provider_key}/status endpoint (letters, digits, _.-)
    token_file: ''  # owner-only (chmod 600) file holding the EarthRanger bearer token; empty sends no Authorization header
    batch_size: 100  # observations per POST request (EarthRanger takes at most 100)
    queue_dir: runs/earthranger-queue  # durable upload queue; observations wait here until the server acknowledges them
    timeout_s: 10.0  # HTTP request timeout
    retry_initial_s: 1.0  # first retry delay after a failed upload; doubles per failure
    retry_max_s: 60.0  # longest delay between upload retries
    live: false  # queue observations during a mission and upload when a link is available
    live_interval_s: 10.0  # seconds between live observations of one animal
geotag:  # pixel to ground geotagging
  max_range_m: 1500.0  # rays whose slant range exceeds this are rejected
  min_depression_deg: 1.0  # rays less than this far below the horizon are rejected
  pixel_anchor: center  # which point of a track's box is geotagged
  gimbal_stabilized: true  # gimbal roll/pitch are horizon-referenced (False: relative to the body)
  attitude_sigma_deg: 0.5  # 1-sigma camera tilt (pitch/roll) uncertainty in degrees
  yaw_sigma_deg: 1.0  # 1-sigma camera heading uncertainty in degrees
  altitude_sigma_m: 1.0  # 1-sigma height-above-ground uncertainty in metres
  position_sigma_m: 0.5  # 1-sigma horizontal GNSS position uncertainty in metres
  velocity_time_constant_s: 2.0  # smoothing time constant of ground speed and course
  forget_after_s: 30.0  # drop a track's smoothing state after this long unseen
  max_camera_rate_deg_s: 30.0  # frames taken while the camera's view turns faster than this are not geotagged: a few tens of milliseconds between a frame and its attitude sample put the ground point tens of metres off
  dem_path: ''  # DEM GeoTIFF (geographic WGS84, metres AMSL) for the ground; empty: flat ground at home
standoff:  # SafetyGovernor standoff limits
  min_distance_m: 100.0  # minimum horizontal distance to any animal (Bennitt et al. 2019)
  min_agl_m: 60.0  # minimum height above ground (Bennitt et al. 2019)
  max_agl_m: 120.0  # maximum height above ground
  max_approach_speed_mps: 2.0  # maximum speed towards any animal (Hartmann et al. 2021)
  max_approach_angle_deg: 45.0  # steepest descent angle near animals (Hartmann et al. 2021)
  approach_zone_m: 300.0  # horizontal radius around an animal where approach limits apply
  allow_unsafe_limits: false  # accept min_distance_m, min_agl_m or approach_zone_m of 0 (that limit switched off)
  cruise_speed_mps: 8.0  # fastest horizontal speed commanded, in any direction; an escape flies this fast
  max_climb_mps: 3.0  # fastest climb commanded
  max_descent_mps: 2.0  # fastest descent commanded
  braking_accel_mps2: 1.0  # deceleration assumed for the vehicle (keep below its real one)
  command_accel_mps2: 2.0  # fastest change of the commanded velocity (keep below the vehicle's)
  position_gain: 0.5  # velocity per metre of error when following a position setpoint (1/s)
  margin_m: 5.0  # buffer kept inside every distance limit
  speed_margin_mps: 0.3  # buffer kept below the approach speed limit
  angle_margin_deg: 5.0  # buffer kept below the approach angle
  retreat_speed_mps: 3.0  # speed of moving away during a retreat, and the least speed back towards the geofence from outside
  retreat_climb_m: 10.0  # a retreat climbs to min_agl_m plus this before moving away
  memory_s: 120.0  # every animal seen, confirmed or not, is avoided this long after it was last seen
  top_speed_mps:  # top speed per species: how fast an unseen animal's keep-out grows, and the speed assumed towards the vehicle when a track's speed or course is unknown
    zebra: 17.9  # zebra: 40 mph (Natural History 1974)
    giraffe: 14.3  # giraffe: 32 mph (Natural History 1974)
    elephant: 11.2  # elephant: 25 mph charging (Natural History 1974); Hutchinson et al. 2003 timed at most 6.8 m/s
    unknown: 22.4  # any other species: 50 mph, lion, wildebeest and Thomson's gazelle (Natural History 1974)
  memory_growth_cap_m: 50.0  # an unseen animal's keep-out grows by its top speed times the time since it was seen, up to this; beyond it the governor assumes the animal stayed this close to where it was seen
  terrain_lookahead_s: 10.0  # with a DEM, min_agl_m holds above the highest ground under the vehicle and along this many seconds of its velocity (max_agl_m above the lowest)
gimbal:  # gimbal pointing at the herd
  mode: stream  # stream: send pitch/yaw; roi: send the herd's location
  stream_rate_hz: 10.0  # how often the app sends a command
  min_pitch_deg: -90.0  # lowest gimbal pitch (-90 = nadir)
  max_pitch_deg: 0.0  # highest gimbal pitch
  deadband_deg: 1.0  # angle changes smaller than this keep the previous command
app:  # onboard service: camera, MAVLink, mission, rates
  source: '0'  # camera: device index, video file, image folder or rtsp:// URL
  mavlink_url: udpin://0.0.0.0:14540  # MAVSDK connection URL, e.g. udpin://0.0.0.0:14540 or serial:///dev/ttyACM0:57600
  profile: configs/missions/follow_herd.yaml  # mission profile YAML, or the name of a profile shipped in configs/missions/, e.g. orbit
  run_dir: runs  # folder that receives one run folder per start
  connect_timeout_s: 30.0  # give up when no autopilot is heard this long
  command_timeout_s: 3.0  # a MAVSDK command without an answer fails after this
  auto_arm: false  # arm the vehicle at start (simulation); False waits for the pilot to arm
  control_rate_hz: 10.0  # mission, governor and setpoint rate
  geotag_height_m: 1.0  # height above ground of the point geotagged (a box centre lies about mid-body)
  max_animal_speed_mps: 8.0  # ground speeds above this are geotag noise: clamped before the governor extrapolates a track (at most standoff.cruise_speed_mps, so that an escape can outrun it)
  herd_fresh_s: 2.0  # tracks seen this recently count as the herd (the governor avoids every track for standoff.memory_s)
  herd_min_age_s: 1.0  # a track counts towards the herd once tracked this long (a brief false positive never does)
  search_gimbal_pitch_deg: -25.0  # gimbal pitch while no herd is in view (yaw follows the vehicle)
  worker_nice: 5  # niceness added to the camera and perception threads, so the control loop runs first
  resume_after_pilot_hold: false  # re-enter offboard after a hold the pilot (or autopilot) chose with the link healthy; False leaves the vehicle to them for the rest of the run
  return_alt_agl_m: 100.0  # the governed return home climbs to this height above home ground first (never descends to it)
  perception_restart_s: 0.5  # pause before a failed perception worker is restarted
failsafe:  # companion-computer failsafes
  perception_stall_s: 1.0  # hold when no perception result arrived for this long
  telemetry_stale_s: 1.0  # hold when the vehicle state has been stale or invalid for this long
  gimbal_stale_s: 1.0  # gimbal attitude older than this (or never received) makes geotagging unavailable
  resume_after_link_loss: true  # re-enter offboard once the link returns after an autopilot link-loss failsafe
  resume_retry_s: 2.0  # seconds between attempts to enter offboard (after a refusal or a link loss)
preflight:  # wildlive preflight thresholds
  connect_timeout_s: 10.0  # FAIL when no autopilot heartbeat within this
  telemetry_timeout_s: 5.0  # wait this long for GPS fix, home, battery, gimbal and GPS time
  camera_timeout_s: 10.0  # FAIL the camera when it delivers no first frame within this
  min_satellites: 6  # a 3D fix with fewer satellites FAILs
  min_battery_pct: 60.0  # FAIL below this battery charge
  require_gimbal: true  # FAIL (not WARN) when no gimbal is discovered
  max_inference_ms: 1000.0  # WARN when one detector window takes longer than this
  planned_mission_s: 0.0  # mission length to plan disk for; 0 takes the profile's max_duration_s
  output_mb_per_s: 0.5  # megabytes the run folder grows per second of mission (video, crops, logs)
  disk_margin: 1.5  # free disk needed = planned size times this
  max_clock_skew_s: 2.0  # FAIL when the system clock and GPS time differ by more than this
security:  # MAVLink 2 message signing
  signing: false  # sign every MAVLink message sent and drop unsigned or badly signed ones received
  key_file: ''  # file with the 32-byte signing key as 64 hex characters, mode 600 (required when signing)
  link_id: 1  # MAVLink signing link id of the app's link
  allow_unsigned_remote: false  # preflight passes an unsigned link on a non-loopback address (anyone reaching it can command the vehicle)
gcs:  # tracking status and counts sent to the GCS
  enabled: true  # send tracking status and counts to the ground station
  tracking_interval_s: 1.0  # CAMERA_TRACKING_GEO_STATUS period while a target is followed
  counts_interval_s: 10.0  # STATUSTEXT period of the confirmed counts
  counts_prefix: WL  # first word of every counts STATUSTEXT
  component_id: 191  # MAVLink component id the messages come from (191: onboard computer)
