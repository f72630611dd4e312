# libFuzzer targets of the readers (-DHDMNET_BUILD_FUZZERS=ON, with clang: CC=clang-14 CXX=clang++-14). Every project
# source compiled in this configuration carries ASan and UBSan; the fuzzers link libFuzzer's main.
# fuzz_<name>: the extension the input file gets, and the reader it exercises (fuzz_readers.cpp).
set(_targets
  "kitti_bin;.bin;POINT_CLOUD" "nuscenes_bin;.pcd.bin;POINT_CLOUD" "pcd;.pcd;POINT_CLOUD" "ply;.ply;POINT_CLOUD"
  "pair_list;.txt;PAIR_LIST" "poses;.txt;POSES" "calib;.txt;CALIB" "transform;.txt;TRANSFORM"
  "checkpoint;.pt;CHECKPOINT" "checkpoint_pickle;.pkl;CHECKPOINT_PICKLE")
list(LENGTH _targets _n)
math(EXPR _last "${_n} - 1")
foreach(i RANGE 0 ${_last} 3)
  math(EXPR j "${i} + 1")
  math(EXPR k "${i} + 2")
  list(GET _targets ${i} name)
  list(GET _targets ${j} suffix)
  list(GET _targets ${k} kind)
  add_executable(fuzz_${name} fuzz_readers.cpp)
  target_compile_definitions(fuzz_${name} PRIVATE HDMNET_FUZZ_${kind}=1 HDMNET_FUZZ_SUFFIX=${suffix})
  target_link_libraries(fuzz_${name} PRIVATE hdmnet_io)
  if(kind MATCHES "^CHECKPOINT")
    target_link_libraries(fuzz_${name} PRIVATE hdmnet_model PkgConfig::LIBZIP)
  endif()
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_compile_options(fuzz_${name} PRIVATE ${HDMNET_WARNINGS})
endforeach()
