# hdmnet_data: datasets in the KITTI and nuScenes layouts (core + nlohmann-json).
add_library(hdmnet_data
  kitti_dataset.cpp
  nuscenes_dataset.cpp
  dataset.cpp
)
target_link_libraries(hdmnet_data PUBLIC hdmnet_io nlohmann_json::nlohmann_json)
target_compile_options(hdmnet_data PRIVATE ${HDMNET_WARNINGS})
