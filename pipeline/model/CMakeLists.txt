# ego4o_model: see docs/ARCHITECTURE.md
