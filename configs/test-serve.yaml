# Test config: the simulated wearer in real time, the model-free estimator, loopback ports 5731/5732.
# Used by tests/test_daemon_cli.cpp (serve + tap, the Python example; the test overrides the endpoints
# with free ports); try it with
#   ego4o serve --config configs/test-serve.yaml   and   ego4o tap --endpoint tcp://127.0.0.1:5731
log_level: warn
model:
  kind: kinematic          # no model needed
stream:
  stale_after_s: 0.3
  calibration:
    window_s: 1.0          # the sim holds a T-pose for 3.5 s at start
publish:
  pub_endpoint: tcp://127.0.0.1:5731
  control_endpoint: tcp://127.0.0.1:5732
  status_period_s: 0.5
  linger_ms: 200
imu:
  - driver: sim
    options:
      motion: builtin:tpose-then-walk
      rate_hz: 60
      speed: 1
