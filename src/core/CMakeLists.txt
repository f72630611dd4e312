# hdmnet_core: point clouds, transforms, I/O, preprocessing, kNN, Kabsch, metrics. Eigen + nanoflann + liblzf only.
add_library(hdmnet_core
  point_cloud.cpp
  random.cpp
  progress.cpp
  transform.cpp
  atomic_file.cpp
  file_fingerprint.cpp
  io.cpp
  io_pcd.cpp
  io_ply.cpp
  kitti.cpp
  transform_io.cpp
  preprocess.cpp
  knn.cpp
  kabsch.cpp
  metrics.cpp
  registration.cpp
  registration_details.cpp
  beam_spacing.cpp
)
target_include_directories(hdmnet_core PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                           $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/generated> $<INSTALL_INTERFACE:include>)
# No public header includes nanoflann: only the project's own sources get it (it is not part of the package).
target_include_directories(hdmnet_core SYSTEM PUBLIC $<BUILD_INTERFACE:${NANOFLANN_INCLUDE_DIR}>)
target_link_libraries(hdmnet_core PUBLIC Eigen3::Eigen Threads::Threads)
if(TARGET liblzf::liblzf)
  target_link_libraries(hdmnet_core PRIVATE liblzf::liblzf)
  target_compile_definitions(hdmnet_core PRIVATE HDMNET_HAVE_LZF=1)
else()
  target_compile_definitions(hdmnet_core PRIVATE HDMNET_HAVE_LZF=0)
endif()
target_compile_options(hdmnet_core PRIVATE ${HDMNET_WARNINGS})
