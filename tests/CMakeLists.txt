# One Catch2 executable and one ctest per tests/test_<unit>.cpp, labelled unit / data / integration.
add_library(ego4o_catch_main OBJECT catch_main.cpp)
target_link_libraries(ego4o_catch_main PUBLIC Catch2::Catch2)

# ego4o_add_test(<name> LABEL <label> LIBS <targets...>)
function(ego4o_add_test name)
  cmake_parse_arguments(T "" "LABEL" "LIBS" ${ARGN})
  add_executable(${name} ${name}.cpp $<TARGET_OBJECTS:ego4o_catch_main>)
  target_link_libraries(${name} PRIVATE Catch2::Catch2 ${T_LIBS})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE EGO4O_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             EGO4O_BINARY_DIR="${PROJECT_BINARY_DIR}")
  add_test(NAME ${name} COMMAND ${name} WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(${name} PROPERTIES LABELS "${T_LABEL}")
endfunction()

ego4o_add_test(test_rotation LABEL unit LIBS ego4o_core)
ego4o_add_test(test_skeleton LABEL unit LIBS ego4o_core)
ego4o_add_test(test_metrics LABEL unit LIBS ego4o_core)
ego4o_add_test(test_clock LABEL unit LIBS ego4o_core)
ego4o_add_test(test_config LABEL unit LIBS ego4o_daemon_lib)
ego4o_add_test(test_npy LABEL unit LIBS ego4o_core)
ego4o_add_test(test_utf8 LABEL unit LIBS ego4o_core)

# Each module's tests live in their own list, so modules grow independently.
foreach(m mocap features imu dataset model encoder stream drivers daemon)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${m}.cmake)
    include(${CMAKE_CURRENT_SOURCE_DIR}/${m}.cmake)
  endif()
endforeach()

add_test(NAME cli_doctor COMMAND ego4o doctor WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(cli_doctor PROPERTIES LABELS "integration" PASS_REGULAR_EXPRESSION "libtorch: +1\\.")
add_test(NAME cli_version COMMAND ego4o --version)
set_tests_properties(cli_version PROPERTIES LABELS "unit" PASS_REGULAR_EXPRESSION "ego4o [0-9]+\\.[0-9]+")
