# ego4o daemon configuration. Every key is optional; the values shown are the defaults, except the two marked
# "shipped setting" (model.kind and the imu list), which say what an omitted key falls back to.
# docs/DAEMON.md explains the threads and queues these keys size; docs/PROTOCOL.md the sockets.
log_level: info            # trace | debug | info | warn | error | off
description: ""            # initial motion description text (changeable over the control socket)

model:
  kind: capture            # shipped setting (omitted: kinematic). capture: the trained model in `dir` (libtorch; models/default ships, `make model`
                           # rebuilds it) | kinematic: no model (rest pose, each sensor's bone follows its
                           # calibrated orientation; tests and fallback)
  dir: models/default      # a model directory (model.json, weights, normalisation statistics)
  threads: 1               # torch intra-op threads: 1 measured fastest on 2 cores (docs/PERFORMANCE.md)
  incremental: true        # decode only what the newest frames depend on (false: the whole window per token)
  decoding: expected       # encoder logits -> decoder: expected (softmax-weighted codebook mean; measured closer
                           # with the shipped model, docs/RESULTS.md) | argmax (conventions.md)

stream:
  model_rate_hz: 30        # every sensor is resampled to this rate on one clock (a whole number); a capture
                           # model must have been trained at it (models/default: 30; checked at load)
  window_tokens: 37        # sliding window in 4-frame token steps (37 = 148 frames = 4.93 s)
  stale_after_s: 0.5       # a sensor silent for longer is masked out until it returns
  ring_capacity: 1024      # samples kept per sensor ring buffer (drop-oldest when full, counted)
  max_latency_s: 0.1       # a frame is emitted at the latest this long after its time, even if a sensor lags
  max_backlog_frames: 90   # when the pipeline falls further behind, older frames are skipped (counted)
  inference_queue: 16      # token steps queued for the inference thread (drop-oldest when full, counted)
  deterministic: false     # true: nothing is dropped (rings, queues and the recorder block their producer)
                           # and frames follow the data clock only, so the output depends on the input
                           # samples alone; `ego4o replay` sets it. Not for live devices: they cannot wait.
  calibration:             # stream::CalibrationConfig (imu-synthesis.md §5)
    at_start: true         # wait for the calibration pose as soon as the daemon starts
    pose: tpose            # tpose (arms along +-X) | npose (arms down)
    window_s: 3.0          # the pose must be held this long
    acc_std_max_mps2: 0.25           # "still": per-axis accelerometer std over the window
    gyro_max_radps: 0.2              # "still": peak |gyro| over the window (sensors that report one)
    orientation_spread_max_rad: 0.05 # "still": max angle of any sample from the window's mean
    required: []           # location codes that must be present to calibrate (empty: whichever are present)
    timeout_s: 30          # a requested calibration fails after this long without a still window
    heading_sensor: H      # the sensor whose forward axis fixes the world heading (else the first calibrated)
    device_world_up: []    # [x, y, z] of the devices' world up axis; empty: measured from gravity
    snap_up_to_axis_deg: 5.0  # a measured up this close to a device-world axis is snapped to it (0: never)
    remove_acc_bias: true  # what the held pose reads beyond gravity is accelerometer bias
    gravity_mps2: 9.81

publish:
  pub_endpoint: tcp://127.0.0.1:5555      # ZeroMQ PUB (an XPUB): topics pose, imu, status, event
  control_endpoint: tcp://127.0.0.1:5556  # ZeroMQ control socket (ROUTER, REP semantics): protobuf Request/Reply
  send_hwm: 1000           # per-subscriber queue (messages) before ZeroMQ drops for that subscriber
  status_period_s: 1.0     # a status message this often; rates and latency percentiles are over this period
  publish_imu: false       # also publish the calibrated model input on topic imu
  num_joints: 22           # local rotations per pose: 22 (SMPL body) or 24 (hands copied from the wrists)
  queue_capacity: 4096     # messages queued for the publisher thread (drop-oldest when full, counted)
  nodrop: false            # true: ZMQ_XPUB_NODROP, a subscriber at its HWM makes the send fail for all
                           # (counted in Status.publish_drops); false: only that subscriber loses it (uncounted)
  linger_ms: 100           # on close, queued messages get at most this long to leave (shutdown never hangs)
  wait_for_subscribers: 0  # start the drivers only after this many subscriptions arrived (slow joiners) ...
  wait_timeout_s: 10       # ... or after this long
  max_request_bytes: 65536 # larger control requests are answered with an error (counted)
  control_timeout_s: 2.0   # a command the pipeline has not taken by then is withdrawn and answered "busy"

record:                    # docs/RECORDING.md
  path: ""                 # non-empty: record every raw input from the start (`ego4o record --out` sets it)
  dir: recordings          # where start_recording with an empty path writes ego4o-YYYYmmdd-HHMMSS.e4rec
  queue_capacity: 16384    # records queued for the writer thread (full: the newest is dropped, counted;
                           # blocks instead when stream.deterministic)
  flush_interval_s: 0.5    # a crash loses at most this much
  flush_records: 1000      # ... or this many records
  sync: false              # fdatasync every chunk (survives power loss; costs ms per flush)

# IMU drivers, by name from the driver registry; each has its own options block (docs/DRIVERS.md).
# Shipped setting: the simulated wearer (omitted: no IMU source).
imu:
  - driver: sim
    options:
      locations: [H, LW, RW, LP, RP]
      rate_hz: 60

# Camera drivers (optional), e.g. `- driver: sim-camera`; only the frame metadata is used and recorded so far.
camera: []
