find_package(benchmark REQUIRED)
add_executable(bench_core bench_core.cpp)
target_link_libraries(bench_core PRIVATE hdmnet_io benchmark::benchmark)
target_compile_options(bench_core PRIVATE ${HDMNET_WARNINGS})
target_compile_definitions(bench_core PRIVATE HDMNET_BENCH_SHARED_DIR="${HDMNET_SHARED_DIR}")

add_executable(bench_model bench_model.cpp)
target_link_libraries(bench_model PRIVATE hdmnet_model benchmark::benchmark)
target_compile_options(bench_model PRIVATE ${HDMNET_WARNINGS})
target_compile_definitions(bench_model PRIVATE HDMNET_BENCH_SHARED_DIR="${HDMNET_SHARED_DIR}"
                                               HDMNET_BENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_precompile_headers(bench_model PRIVATE <torch/torch.h>)

add_executable(bench_sim bench_sim.cpp)
target_link_libraries(bench_sim PRIVATE hdmnet_sim benchmark::benchmark)
target_compile_options(bench_sim PRIVATE ${HDMNET_WARNINGS})

add_executable(bench_classical bench_classical.cpp)
target_link_libraries(bench_classical PRIVATE hdmnet_classical hdmnet_io benchmark::benchmark)
target_compile_options(bench_classical PRIVATE ${HDMNET_WARNINGS})
target_compile_definitions(bench_classical PRIVATE HDMNET_BENCH_SHARED_DIR="${HDMNET_SHARED_DIR}")

# Refinement variants on the real KITTI pairs, from the shipped network's estimate (a plain program: it reports errors
# beside times). Needs the classical methods and the network.
if(TARGET hdmnet_classical)
  add_executable(bench_refine bench_refine.cpp)
  target_link_libraries(bench_refine PRIVATE hdmnet_classical hdmnet_model hdmnet_eval)
  target_compile_options(bench_refine PRIVATE ${HDMNET_WARNINGS})
  target_compile_definitions(bench_refine PRIVATE HDMNET_BENCH_SHARED_DIR="${HDMNET_SHARED_DIR}"
                                                  HDMNET_BENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

add_executable(bench_train_ops bench_train_ops.cpp)
target_link_libraries(bench_train_ops PRIVATE hdmnet_model)
target_compile_options(bench_train_ops PRIVATE ${HDMNET_WARNINGS})
target_precompile_headers(bench_train_ops PRIVATE <torch/torch.h>)
