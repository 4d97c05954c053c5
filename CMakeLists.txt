# ego4o: live full-body motion capture from sparse wearable IMUs.
cmake_minimum_required(VERSION 3.25)
project(ego4o VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(EGO4O_BUILD_TESTS "Build the Catch2 test suite" ON)

# Every dependency is a Debian 12 package (scripts/install-deps.sh).
find_package(Torch REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(cppzmq REQUIRED)
find_package(spdlog REQUIRED)
find_package(Protobuf REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)
pkg_check_modules(HIDAPI REQUIRED IMPORTED_TARGET hidapi-hidraw)
if(EGO4O_BUILD_TESTS)
  find_package(Catch2 2 REQUIRED)  # Debian 12 ships Catch2 2.13 (header-only)
endif()

# Torch's CMake config adds flags globally; keep our own warnings on our targets only.
set(EGO4O_WARNINGS -Wall -Wextra -Wpedantic -Wno-unused-parameter)

add_subdirectory(pipeline)
add_subdirectory(proto)
add_subdirectory(drivers)
add_subdirectory(daemon)

if(EGO4O_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
