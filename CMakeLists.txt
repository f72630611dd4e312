cmake_minimum_required(VERSION 3.18)
project(hdmnet VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(HDMNET_BUILD_TESTS "Build the GoogleTest suite" ON)
option(HDMNET_BUILD_BENCHMARKS "Build the Google Benchmark executables" ON)

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

# Warnings apply to project code only (dependencies are included as SYSTEM).
set(HDMNET_WARNINGS -Wall -Wextra)

find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_path(NANOFLANN_INCLUDE_DIR nanoflann.hpp REQUIRED)
find_package(liblzf REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

# Where the shared validation data lives (../shared next to the checkout); tests skip when it is absent.
set(HDMNET_SHARED_DIR "${CMAKE_SOURCE_DIR}/../shared" CACHE PATH "The project's shared/ folder (real KITTI scans)")

configure_file(include/hdmnet/version.h.in ${CMAKE_BINARY_DIR}/generated/hdmnet/version.h @ONLY)

add_subdirectory(src/core)
add_subdirectory(src/data)
add_subdirectory(src/sim)
# The network: the only part that needs LibTorch (libtorch-dev, or PyTorch's LibTorch via CMAKE_PREFIX_PATH).
find_package(Torch REQUIRED)
add_subdirectory(src/model)
add_subdirectory(src/train)
add_subdirectory(src/classical)
add_subdirectory(src/viz)
add_subdirectory(src/eval)
add_subdirectory(src/cli)

if(HDMNET_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(HDMNET_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
