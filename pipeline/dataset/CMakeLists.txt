# ego4o_dataset: see docs/ARCHITECTURE.md
