# hdmnet_sim: the LiDAR scan simulator (sensor models, procedural worlds, Embree ray casting, dataset writers,
# realism statistics and bird's-eye images). Core + data + Embree 3 + Cairo.
find_package(embree 3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)

# The sensor profiles (sensors/*.json) built into the library as {"name", R"(json)"} pairs: sensor_by_name finds
# them without a data folder. Configuring again when one changes or is added.
file(GLOB HDMNET_SENSOR_PROFILES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/sensors/*.json)
set(_profiles "")
foreach(_file ${HDMNET_SENSOR_PROFILES})
  get_filename_component(_name ${_file} NAME_WE)
  file(READ ${_file} _text)
  string(APPEND _profiles "{\"${_name}\", R\"hdmnet_profile(${_text})hdmnet_profile\"},\n")
endforeach()
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${HDMNET_SENSOR_PROFILES})
file(WRITE ${PROJECT_BINARY_DIR}/sensor_profiles.inc.new "${_profiles}")
configure_file(${PROJECT_BINARY_DIR}/sensor_profiles.inc.new ${PROJECT_BINARY_DIR}/generated/hdmnet/sim/sensor_profiles.inc
               COPYONLY)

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
target_link_libraries(hdmnet_sim PUBLIC hdmnet_io hdmnet_data PRIVATE embree nlohmann_json::nlohmann_json PkgConfig::CAIRO)
target_compile_options(hdmnet_sim PRIVATE ${HDMNET_WARNINGS})
