# The Debian package (`make deb`, or `cpack -G DEB` in the build folder): the `hdmnet` tool, the libraries and
# headers, the CMake package, the Python module (/usr/lib/python3/dist-packages, where Debian's python3 looks) and
# the shipped model (/usr/share/hdmnet/models). dpkg-shlibdeps derives the library dependencies (LibTorch, Open3D,
# Cairo, ...) from the binaries themselves.
install(FILES ${PROJECT_SOURCE_DIR}/LICENSE DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/hdmnet RENAME copyright)
install(FILES ${PROJECT_SOURCE_DIR}/README.md ${PROJECT_SOURCE_DIR}/CHANGELOG.md ${PROJECT_SOURCE_DIR}/docs/model_card.md
        DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/hdmnet OPTIONAL)

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME hdmnet)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_VENDOR "the hdmnet authors")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "LiDAR scan registration with HDMNet (WACV 2024) on LibTorch, with ICP, FGR and RANSAC")
set(CPACK_PACKAGE_DESCRIPTION
    "Registers two outdoor LiDAR scans (KITTI .bin, nuScenes .pcd.bin, PCD, PLY) with the hierarchical matching\n"
    "network HDMNet and returns T_target_source, a confidence and a valid flag. Includes the classical methods\n"
    "(ICP, FGR, RANSAC on FPFH), a LiDAR simulator, training with c10d Gloo, the paper's evaluation, a C++\n"
    "library with a CMake package, a Python module and a model trained on simulated HDL-64E scans.")
set(CPACK_RESOURCE_FILE_LICENSE ${PROJECT_SOURCE_DIR}/LICENSE)
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)  # hdmnet_<version>_<arch>.deb
set(CPACK_DEBIAN_PACKAGE_MAINTAINER "the hdmnet authors")
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# Not seen by dpkg-shlibdeps: the Python module needs Debian's python3 and NumPy; LibTorch only recommends a BLAS,
# and without OpenBLAS its matrix products run about 20x slower; the headers need the -dev packages a consumer
# compiles against (the CMake package finds them).
set(CPACK_DEBIAN_PACKAGE_DEPENDS "python3, python3-numpy, libopenblas0-openmp")
set(CPACK_DEBIAN_PACKAGE_SUGGESTS "libtorch-dev, libopen3d-dev, libeigen3-dev, nlohmann-json3-dev")
set(CPACK_SOURCE_IGNORE_FILES "/build.*/;/runs/;/\\\\.git/")
include(CPack)
