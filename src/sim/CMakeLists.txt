# hdmnet_sim: the LiDAR scan simulator (sensor models, procedural worlds, Embree ray casting, dataset writers,
# realism statistics and bird's-eye images). Core + data + Embree 3 + Cairo.
find_package(embree 3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)

add_library(hdmnet_sim
  sensor.cpp
  mesh.cpp
  raycaster.cpp
  route.cpp
  objects.cpp
  world.cpp
  world_scene_params.cpp
  world_roads.cpp
  world_placement.cpp
  world_scenes.cpp
  world_terrain.cpp
  scan.cpp
  realism.cpp
  bev.cpp
  nuscenes_writer.cpp
  simulate.cpp
)
target_link_libraries(hdmnet_sim PUBLIC hdmnet_core hdmnet_data PRIVATE embree nlohmann_json::nlohmann_json PkgConfig::CAIRO)
target_compile_options(hdmnet_sim PRIVATE ${HDMNET_WARNINGS})
