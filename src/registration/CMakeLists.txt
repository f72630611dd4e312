# hdmnet_registration (namespace hdmnet): the method API every front end calls: RegistrationMethod,
# RegistrationResult and its Timings, register_scans, the method registry, the verification's thresholds, and the
# per-layer details a method may report (drawn by viz). Depends on geometry only.
add_library(hdmnet_registration
  registration.cpp
  registration_details.cpp
)
target_link_libraries(hdmnet_registration PUBLIC hdmnet_geometry)
target_compile_options(hdmnet_registration PRIVATE ${HDMNET_WARNINGS})
