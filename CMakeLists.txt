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
# A machine with LibTorch (e.g. PyTorch's, on a GPU box) but none of the Debian packages: build only what training
# and network registration need (core, data, model, train; `hdmnet` with info, convert, register, train), with the
# header-only dependencies from HDMNET_THIRD_PARTY_DIR (scripts/bundle_headers.sh) and liblzf / Cairo optional.
option(HDMNET_TRAIN_ONLY "Build only the training and registration tool (no Open3D, Embree, tests)" OFF)
set(HDMNET_THIRD_PARTY_DIR "" CACHE PATH "Folder with include/ of Eigen, nanoflann, CLI11, nlohmann-json (bundled)")
if(HDMNET_TRAIN_ONLY)
  set(HDMNET_BUILD_TESTS OFF CACHE BOOL "" FORCE)
  set(HDMNET_BUILD_BENCHMARKS OFF CACHE BOOL "" FORCE)
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

# Warnings apply to project code only (dependencies are included as SYSTEM).
set(HDMNET_WARNINGS -Wall -Wextra)

find_package(Threads REQUIRED)
if(HDMNET_TRAIN_ONLY)
  # Installed packages when present, else the bundled headers as plain interface targets.
  set(_bundled "${HDMNET_THIRD_PARTY_DIR}/include")
  find_package(Eigen3 3.3 QUIET NO_MODULE)
  if(NOT TARGET Eigen3::Eigen)
    find_path(HDMNET_EIGEN_DIR Eigen/Core HINTS "${_bundled}/eigen3" "${_bundled}" REQUIRED NO_DEFAULT_PATH)
    add_library(Eigen3::Eigen INTERFACE IMPORTED)
    target_include_directories(Eigen3::Eigen SYSTEM INTERFACE "${HDMNET_EIGEN_DIR}")
  endif()
  find_package(CLI11 QUIET)
  if(NOT TARGET CLI11::CLI11)
    find_path(HDMNET_CLI11_DIR CLI/CLI.hpp HINTS "${_bundled}" REQUIRED NO_DEFAULT_PATH)
    add_library(CLI11::CLI11 INTERFACE IMPORTED)
    target_include_directories(CLI11::CLI11 SYSTEM INTERFACE "${HDMNET_CLI11_DIR}")
  endif()
  find_package(nlohmann_json 3 QUIET)
  if(NOT TARGET nlohmann_json::nlohmann_json)
    find_path(HDMNET_JSON_DIR nlohmann/json.hpp HINTS "${_bundled}" REQUIRED NO_DEFAULT_PATH)
    add_library(nlohmann_json::nlohmann_json INTERFACE IMPORTED)
    target_include_directories(nlohmann_json::nlohmann_json SYSTEM INTERFACE "${HDMNET_JSON_DIR}")
  endif()
  find_path(NANOFLANN_INCLUDE_DIR nanoflann.hpp HINTS "${_bundled}" REQUIRED)
  find_package(liblzf QUIET)
else()
  find_package(Eigen3 3.3 REQUIRED NO_MODULE)
  find_path(NANOFLANN_INCLUDE_DIR nanoflann.hpp REQUIRED)
  find_package(liblzf REQUIRED)
  find_package(CLI11 REQUIRED)
  find_package(nlohmann_json 3 REQUIRED)
endif()

# Where the shared validation data lives (../shared next to the checkout); tests skip when it is absent.
set(HDMNET_SHARED_DIR "${CMAKE_SOURCE_DIR}/../shared" CACHE PATH "The project's shared/ folder (real KITTI scans)")

configure_file(include/hdmnet/version.h.in ${CMAKE_BINARY_DIR}/generated/hdmnet/version.h @ONLY)

add_subdirectory(src/core)
add_subdirectory(src/data)
if(NOT HDMNET_TRAIN_ONLY)
  add_subdirectory(src/sim)
endif()
# The network: the only part that needs LibTorch (libtorch-dev, or PyTorch's LibTorch via CMAKE_PREFIX_PATH).
find_package(Torch REQUIRED)
add_subdirectory(src/model)
# Pictures (Cairo): required for the full build, optional for the training-only one (training curves then stay in
# the log and the checkpoint).
add_subdirectory(src/viz)
add_subdirectory(src/train)
if(NOT HDMNET_TRAIN_ONLY)
  add_subdirectory(src/classical)
  add_subdirectory(src/eval)
endif()
add_subdirectory(src/cli)

if(HDMNET_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(HDMNET_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
