# hdmnet_classical: the classical baselines (identity, ICP point-to-point / point-to-plane, FGR, RANSAC on FPFH)
# on Open3D 0.16. Open3D is a PRIVATE dependency: no public header includes it, so dependants don't compile it.
find_package(Open3D REQUIRED)
find_package(OpenMP REQUIRED)
# hdmnet_classical is static, so whatever links it (tests, eval, CLI) in other folders links these too: make the
# imported targets visible project-wide.
foreach(t Open3D::Open3D Open3D::3rdparty_eigen3 Open3D::3rdparty_fmt OpenMP::OpenMP_CXX)
  if(TARGET ${t})
    get_target_property(_global ${t} IMPORTED_GLOBAL)
    if(NOT _global)
      set_target_properties(${t} PROPERTIES IMPORTED_GLOBAL TRUE)
    endif()
  endif()
endforeach()

add_library(hdmnet_classical
  open3d_util.cpp
  icp.cpp
  features.cpp
  methods.cpp
  method_registry.cpp
)
target_link_libraries(hdmnet_classical PUBLIC hdmnet_registration PRIVATE Open3D::Open3D OpenMP::OpenMP_CXX)
target_include_directories(hdmnet_classical SYSTEM PRIVATE ${NANOFLANN_INCLUDE_DIR})
target_compile_options(hdmnet_classical PRIVATE ${HDMNET_WARNINGS})
