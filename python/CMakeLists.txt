# `import hdmnet`: the pybind11 module over hdmnet_methods (every method by name) and the core's readers. Built into
# build/python/ (PYTHONPATH=build/python); installed to PREFIX/lib/python3/dist-packages.
find_package(pybind11 2.6 CONFIG REQUIRED)
pybind11_add_module(hdmnet_python MODULE hdmnet_module.cpp)
set_target_properties(hdmnet_python PROPERTIES OUTPUT_NAME hdmnet LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python)
target_link_libraries(hdmnet_python PRIVATE hdmnet_methods hdmnet_io ${CMAKE_DL_LIBS})
target_compile_options(hdmnet_python PRIVATE ${HDMNET_WARNINGS})
target_compile_definitions(hdmnet_python PRIVATE
  HDMNET_INSTALL_MODEL_DIR="${CMAKE_INSTALL_FULL_DATADIR}/hdmnet/models")
install(TARGETS hdmnet_python LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/python3/dist-packages)
