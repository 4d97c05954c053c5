# ego4o_mocap: see docs/ARCHITECTURE.md
