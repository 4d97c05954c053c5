# ego4o daemon configuration. Every key is optional; the values shown are the defaults.
log_level: info            # trace | debug | info | warn | error | off
description: ""            # initial motion description text (changeable over the control socket)

model:
  dir: models/default      # a model directory (model.json, weights, normalisation statistics)
  threads: 2               # torch intra-op threads

stream:
  model_rate_hz: 30        # every sensor is resampled to this rate on one clock
  window_tokens: 37        # sliding window in 4-frame token steps (37 = 148 frames = 4.93 s)
  stale_after_s: 0.5       # a sensor silent for longer is masked out until it returns
  ring_capacity: 1024      # samples kept per sensor ring buffer (drop-oldest when full)

publish:
  pub_endpoint: tcp://127.0.0.1:5555      # ZeroMQ PUB: topics pose, imu, status
  control_endpoint: tcp://127.0.0.1:5556  # ZeroMQ REP: protobuf control requests
  send_hwm: 1000           # per-subscriber queue before ZeroMQ drops (counted)
  status_period_s: 1.0
  publish_imu: false

# IMU drivers, by name from the driver registry; each has its own options block.
imu:
  - driver: sim
    options:
      locations: [H, LW, RW, LP, RP]
      rate_hz: 60
