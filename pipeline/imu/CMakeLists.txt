# ego4o_imu: see docs/ARCHITECTURE.md
