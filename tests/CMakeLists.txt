find_package(GTest REQUIRED)
include(GoogleTest)
set(HDMNET_TESTS_DIR ${CMAKE_CURRENT_SOURCE_DIR})

# hdmnet_add_test(NAME SOURCES... LIBS ...): one GoogleTest executable, its tests registered with ctest.
function(hdmnet_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_options(${name} PRIVATE ${HDMNET_WARNINGS})
  target_compile_definitions(${name} PRIVATE
    HDMNET_SHARED_DIR="${HDMNET_SHARED_DIR}"
    HDMNET_TEST_FIXTURES_DIR="${HDMNET_TESTS_DIR}/fixtures")
  target_include_directories(${name} PRIVATE ${HDMNET_TESTS_DIR})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

hdmnet_add_test(test_geometry
  SOURCES
    geometry/test_point_cloud.cpp
    geometry/test_preprocess.cpp
    geometry/test_knn.cpp
    geometry/test_kabsch.cpp
    geometry/test_metrics.cpp
  LIBS hdmnet_geometry)
hdmnet_add_test(test_io
  SOURCES
    io/test_io.cpp
    io/test_kitti.cpp
    io/test_transform_io.cpp
    io/test_real_kitti.cpp
    io/test_fuzz_regressions.cpp
  LIBS hdmnet_io liblzf::liblzf)
hdmnet_add_test(test_registration SOURCES registration/test_layer_diagnostics.cpp LIBS hdmnet_registration)

hdmnet_add_test(test_data SOURCES data/test_kitti_dataset.cpp LIBS hdmnet_data)
hdmnet_add_test(test_datasets
  SOURCES data/test_kitti_input.cpp data/test_nuscenes_dataset.cpp data/test_pair_loader.cpp
  LIBS hdmnet_data nlohmann_json::nlohmann_json)
hdmnet_add_test(test_sim
  SOURCES sim/test_raycaster.cpp sim/test_scan.cpp sim/test_simulate.cpp sim/test_beam_spacing.cpp
  LIBS hdmnet_sim hdmnet_data)
hdmnet_add_test(test_sim_cli SOURCES sim/test_simulate_cli.cpp LIBS hdmnet_data)
target_compile_definitions(test_sim_cli PRIVATE HDMNET_CLI="$<TARGET_FILE:hdmnet>")
add_dependencies(test_sim_cli hdmnet)

add_subdirectory(cli)

add_test(NAME RealKitti.Sha256Sums COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_sha256.sh ${HDMNET_SHARED_DIR})
set_tests_properties(RealKitti.Sha256Sums PROPERTIES SKIP_RETURN_CODE 77)

# The formatting gate: every C++ file as .clang-format makes it (scripts/install-deps.sh installs clang-format).
find_program(HDMNET_CLANG_FORMAT NAMES clang-format-14 clang-format REQUIRED)
add_test(NAME Style.ClangFormat COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_format.sh ${PROJECT_SOURCE_DIR}
         ${HDMNET_CLANG_FORMAT})
set_tests_properties(Style.ClangFormat PROPERTIES SKIP_RETURN_CODE 77)

add_subdirectory(classical)
add_subdirectory(viz)
add_subdirectory(eval)
add_subdirectory(model)
add_subdirectory(train)
if(TARGET hdmnet_classical AND TARGET hdmnet_sim)  # the RANSAC fallback; simulated scans
  add_subdirectory(methods)
endif()

# `import hdmnet` (python/): pytest over the module, against known transforms and the CLI.
if(HDMNET_BUILD_PYTHON)
  add_test(NAME Python.pytest
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(Python.pytest PROPERTIES TIMEOUT 900 ENVIRONMENT
    "PYTHONPATH=${PROJECT_BINARY_DIR}/python;PYTHONDONTWRITEBYTECODE=1;HDMNET_CLI=$<TARGET_FILE:hdmnet>;HDMNET_SHARED_DIR=${HDMNET_SHARED_DIR}")
endif()

# Interrupted runs lose nothing: eval and train killed with SIGKILL at random moments and resumed, and a full disk
# during a results write and a checkpoint (scripts/fault_injection.sh; by hand with its full count, KILLS=20).
if(NOT HDMNET_TRAIN_ONLY)
  add_test(NAME Faults.KilledAndFullDiskRunsResume COMMAND ${PROJECT_SOURCE_DIR}/scripts/fault_injection.sh)
  set_tests_properties(Faults.KilledAndFullDiskRunsResume PROPERTIES TIMEOUT 900 ENVIRONMENT
    "KILLS=3;HDMNET=$<TARGET_FILE:hdmnet>")
endif()

# The CMake package: install into a fresh prefix, build a consumer project with find_package(hdmnet), register.
if(HDMNET_BUILD_PYTHON)  # the check writes its scans with NumPy
  add_test(NAME Package.FindPackageConsumer
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/package/check_package.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR}
                   $<TARGET_FILE:hdmnet> ${Python3_EXECUTABLE})
  set_tests_properties(Package.FindPackageConsumer PROPERTIES TIMEOUT 900)
endif()

# The docs stay true: every generated table and figure equals what its committed result files give, tables of the
# shipped model were measured with its bytes, the pictures were drawn by it, runs/ tracks only runs/MANIFEST; and
# the tree speaks of what the project is, not of how it was developed (scripts/update_docs.py).
if(Python3_EXECUTABLE)
  set(HDMNET_DOCS_PYTHON ${Python3_EXECUTABLE})
else()
  find_program(HDMNET_DOCS_PYTHON NAMES python3 HINTS /usr/bin REQUIRED)
endif()
add_test(NAME Docs.FiguresMatchTheirResultFiles
         COMMAND ${HDMNET_DOCS_PYTHON} ${PROJECT_SOURCE_DIR}/scripts/update_docs.py --check)
add_test(NAME Docs.WordsOfTheProjectOnly
         COMMAND ${HDMNET_DOCS_PYTHON} ${PROJECT_SOURCE_DIR}/scripts/update_docs.py --check-words)
# The checks themselves, on a small tree of their own: hand-computed tables, and each fault they must catch.
add_test(NAME Docs.UpdateDocsOnATreeOfItsOwn
         COMMAND ${HDMNET_DOCS_PYTHON} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/docs)
set_tests_properties(Docs.UpdateDocsOnATreeOfItsOwn PROPERTIES ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1")

# The analyses of the experiments (scripts/error_axes.py, scripts/match_residuals.py, scripts/sweep_deskew.py) on
# errors and sweeps made by hand.
add_test(NAME Scripts.ErrorAnalysesFindTheErrorsMadeByHand
         COMMAND ${HDMNET_DOCS_PYTHON} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/scripts)
set_tests_properties(Scripts.ErrorAnalysesFindTheErrorsMadeByHand PROPERTIES ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1")

# The Debian package (`make deb`): built with CPack, its contents checked, unpacked into a scratch root and used.
if(HDMNET_BUILD_PYTHON AND NOT HDMNET_TRAIN_ONLY)
  add_test(NAME Package.DebianPackage
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/package/check_deb.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR}
                   $<TARGET_FILE:hdmnet> ${Python3_EXECUTABLE} ${HDMNET_SHARED_DIR})
  set_tests_properties(Package.DebianPackage PROPERTIES TIMEOUT 900)
endif()
