# `make demo` (scripts/demo.sh): the shipped model on the simulated wearer (a T-pose to calibrate, then a walk),
# all five IMUs at 60 Hz in real time. Endpoints are given on the command line.
log_level: info
model:
  kind: capture
  dir: models/default
  threads: 1               # a few ms of compute per frame; 1 thread measured fastest on 2 cores (docs/PERFORMANCE.md)
  incremental: true
  decoding: expected
stream:
  calibration:
    window_s: 1.0          # the sim holds its T-pose for 3.5 s
imu:
  - driver: sim
    options:
      locations: [H, LW, RW, LP, RP]
      rate_hz: 60
