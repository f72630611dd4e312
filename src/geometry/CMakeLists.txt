# hdmnet_geometry (namespace hdmnet::geometry): point clouds, transforms, voxels and sampling (prepare_pair), kNN,
# Kabsch, plane fits, the registration errors and recall curves, beam spacing. Eigen and nanoflann only.
add_library(hdmnet_geometry
  point_cloud.cpp
  transform.cpp
  preprocess.cpp
  knn.cpp
  kabsch.cpp
  metrics.cpp
  beam_spacing.cpp
  plane_fit.cpp
)
# No public header includes nanoflann: only the project's own sources get it (it is not part of the package).
target_include_directories(hdmnet_geometry SYSTEM PUBLIC $<BUILD_INTERFACE:${NANOFLANN_INCLUDE_DIR}>)
target_link_libraries(hdmnet_geometry PUBLIC hdmnet_core Eigen3::Eigen)
target_compile_options(hdmnet_geometry PRIVATE ${HDMNET_WARNINGS})
