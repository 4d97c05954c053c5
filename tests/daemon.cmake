# Tests of the capture daemon runtime (daemon/runtime, pipeline/stream/estimator.h, the serve/tap/record/replay commands).
ego4o_add_test(test_daemon_latency LABEL unit LIBS ego4o_runtime)
ego4o_add_test(test_daemon_control LABEL unit LIBS ego4o_runtime)
ego4o_add_test(test_daemon_estimator LABEL unit LIBS ego4o_runtime)
ego4o_add_test(test_daemon_ingest LABEL unit LIBS ego4o_runtime)
ego4o_add_test(test_daemon_config LABEL unit LIBS ego4o_runtime)
ego4o_add_test(test_daemon_signals LABEL unit LIBS ego4o_runtime)

# In-process daemons on loopback ports the OS picks (tcp://127.0.0.1:0), each bounded to seconds.
ego4o_add_test(test_daemon_live LABEL integration LIBS ego4o_runtime)
ego4o_add_test(test_daemon_replay LABEL integration LIBS ego4o_runtime)
ego4o_add_test(test_daemon_robust LABEL integration LIBS ego4o_runtime)
foreach(t test_daemon_live test_daemon_replay test_daemon_robust)
  set_tests_properties(${t} PROPERTIES TIMEOUT 120)
endforeach()

# The executable end to end: serve/tap/record/replay as child processes on free loopback ports with
# per-process temporary folders (two runs of the suite at once, e.g. two build dirs, do not collide), and
# the Python example.
ego4o_add_test(test_daemon_cli LABEL integration LIBS ego4o_runtime)
add_dependencies(test_daemon_cli ego4o)
if(TARGET ego4o_python_proto)
  add_dependencies(test_daemon_cli ego4o_python_proto)
endif()
target_compile_definitions(test_daemon_cli PRIVATE EGO4O_EXE="$<TARGET_FILE:ego4o>"
                                                   EGO4O_PY_PROTO_DIR="${EGO4O_PY_PROTO_DIR}")
set_tests_properties(test_daemon_cli PROPERTIES TIMEOUT 180)
