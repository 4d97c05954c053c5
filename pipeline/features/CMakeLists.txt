# ego4o_features: see docs/ARCHITECTURE.md
