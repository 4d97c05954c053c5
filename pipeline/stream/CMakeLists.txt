# ego4o_stream: see docs/ARCHITECTURE.md
