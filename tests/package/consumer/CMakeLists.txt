# A user's project on the installed package (tests/package/check_package.sh builds it against a fresh prefix).
cmake_minimum_required(VERSION 3.18)
project(hdmnet_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(hdmnet 1.0 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE hdmnet::methods hdmnet::io)
target_compile_definitions(consumer PRIVATE HDMNET_MODEL="${hdmnet_MODEL_DIR}/hdmnet_kitti.pt")
