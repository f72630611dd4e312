# hdmnet_io (namespace hdmnet::io): scan files (KITTI .bin, nuScenes .pcd.bin, PCD, PLY), KITTI poses, calibration
# and pair lists, transform files, atomic writes and file fingerprints. liblzf for compressed PCD when present.
add_library(hdmnet_io
  atomic_file.cpp
  file_fingerprint.cpp
  io.cpp
  io_pcd.cpp
  pcd_header.cpp
  io_ply.cpp
  kitti.cpp
  transform_io.cpp
)
target_link_libraries(hdmnet_io PUBLIC hdmnet_geometry)
if(TARGET liblzf::liblzf)
  target_link_libraries(hdmnet_io PRIVATE liblzf::liblzf)
  target_compile_definitions(hdmnet_io PRIVATE HDMNET_HAVE_LZF=1)
else()
  target_compile_definitions(hdmnet_io PRIVATE HDMNET_HAVE_LZF=0)
endif()
target_compile_options(hdmnet_io PRIVATE ${HDMNET_WARNINGS})
