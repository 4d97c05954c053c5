# Wire schema (protobuf) of poses, IMU frames, status and control.
