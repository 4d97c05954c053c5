# Test config: the simulated wearer as fast as possible (virtual clock) for 6 s of stream time,
# deterministic (nothing dropped), waiting for one subscriber; loopback ports 5741/5742.
# Used by tests/test_daemon_cli.cpp (with free ports): `ego4o record --config configs/test-record.yaml --out X`,
# then `ego4o replay X`.
log_level: warn
model:
  kind: kinematic
stream:
  stale_after_s: 0.3
  deterministic: true
  calibration:
    window_s: 1.0
publish:
  pub_endpoint: tcp://127.0.0.1:5741
  control_endpoint: tcp://127.0.0.1:5742
  send_hwm: 100000         # a burst of 6 s of poses must not hit the high-water mark
  wait_for_subscribers: 1  # the run lasts well under a second: let `ego4o tap` connect first
  wait_timeout_s: 10
  linger_ms: 500
imu:
  - driver: sim
    options:
      motion: builtin:tpose-then-walk
      rate_hz: 60
      speed: 0
      duration_s: 6
      disconnect:
        - {location: LW, at_s: 4.5, for_s: 0.6}
