# The CMake package: `find_package(hdmnet)` gives hdmnet::geometry, hdmnet::io, hdmnet::registration, hdmnet::methods, hdmnet::model, ... (the same
# names as the ALIAS targets of a build that add_subdirectory()s this project). Installs the libraries, their
# headers, the `hdmnet` tool and the shipped models (share/hdmnet/models/).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

# Library targets of this build (the training-only build has no classical, eval or sim).
set(_hdmnet_libraries core geometry io registration data model methods)
foreach(_lib classical eval viz train)
  if(TARGET hdmnet_${_lib})
    list(APPEND _hdmnet_libraries ${_lib})
  endif()
endforeach()
set(_hdmnet_targets "")
foreach(_lib ${_hdmnet_libraries})
  add_library(hdmnet::${_lib} ALIAS hdmnet_${_lib})
  set_target_properties(hdmnet_${_lib} PROPERTIES EXPORT_NAME ${_lib} OUTPUT_NAME hdmnet_${_lib})
  list(APPEND _hdmnet_targets hdmnet_${_lib})
endforeach()

install(TARGETS ${_hdmnet_targets} EXPORT hdmnetTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS hdmnet RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# Headers of the exported libraries (the simulator is reached through the `hdmnet simulate` tool).
install(DIRECTORY include/hdmnet DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
        FILES_MATCHING PATTERN "*.h" PATTERN "sim" EXCLUDE)
install(FILES ${PROJECT_BINARY_DIR}/generated/hdmnet/version.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/hdmnet)
# The sensor profiles, to copy and edit for a sensor of one's own (the library has them built in).
install(DIRECTORY sensors/ DESTINATION ${CMAKE_INSTALL_DATADIR}/hdmnet/sensors FILES_MATCHING PATTERN "*.json")
# The shipped models, one per sensor (hdmnet_kitti.pt for the HDL-64E, hdmnet_hdl32e.pt, ...: `register --sensor`).
install(DIRECTORY models/ DESTINATION ${CMAKE_INSTALL_DATADIR}/hdmnet/models FILES_MATCHING PATTERN "hdmnet_*.pt")

set(HDMNET_PACKAGE_HAS_CLASSICAL OFF)
if(TARGET hdmnet_classical)
  set(HDMNET_PACKAGE_HAS_CLASSICAL ON)
endif()
set(HDMNET_PACKAGE_HAS_VIZ OFF)
if(TARGET hdmnet_viz)
  set(HDMNET_PACKAGE_HAS_VIZ ON)
endif()
set(HDMNET_PACKAGE_HAS_LIBZIP OFF)
if(TARGET PkgConfig::LIBZIP)
  set(HDMNET_PACKAGE_HAS_LIBZIP ON)
endif()
set(HDMNET_PACKAGE_HAS_LZF OFF)
if(TARGET liblzf::liblzf)
  set(HDMNET_PACKAGE_HAS_LZF ON)
endif()
install(EXPORT hdmnetTargets NAMESPACE hdmnet:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/hdmnet)
configure_package_config_file(cmake/hdmnetConfig.cmake.in ${PROJECT_BINARY_DIR}/hdmnetConfig.cmake PATH_VARS CMAKE_INSTALL_DATADIR
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/hdmnet)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/hdmnetConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/hdmnetConfig.cmake ${PROJECT_BINARY_DIR}/hdmnetConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/hdmnet)
