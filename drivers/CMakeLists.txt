# Driver plugins: one folder per driver, listed in one explicit registry (drivers/registry.h).
add_subdirectory(replay)  # ego4o_recording: the crash-safe recording file format (writer and reader)
