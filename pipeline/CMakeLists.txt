# One target per module; core has neither libtorch nor ZeroMQ in it.
add_subdirectory(core)
