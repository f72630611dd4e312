// consumer METHOD SRC TGT: registers two scans with any method of the installed hdmnet, prints T_target_source.
#include <cstdio>
#include <map>
#include <string>

#include "hdmnet/io/io.h"
#include "hdmnet/methods/default_registry.h"
#include "hdmnet/registration/registration.h"

int main(int argc, char** argv) {
  if (argc != 4) return std::fprintf(stderr, "usage: consumer METHOD SRC TGT\n"), 2;
  hdmnet::configure_libraries(0);  // LibTorch on every core, Open3D quiet: process-wide, once
  std::map<std::string, std::string> settings;
  if (hdmnet::method_uses_model(argv[1])) settings["model"] = HDMNET_MODEL;  // the shipped one
  hdmnet::MethodConfig config = hdmnet::front_end_config(0, 1, settings);
  const auto method = hdmnet::default_method_registry().create(argv[1], config);
  const hdmnet::RegistrationResult r =
      hdmnet::register_scans(*method, hdmnet::io::read_point_cloud(argv[2]), hdmnet::io::read_point_cloud(argv[3]));
  const Eigen::Matrix4d M = r.T_target_source.matrix();
  for (int i = 0; i < 4; ++i) std::printf("%.9f %.9f %.9f %.9f\n", M(i, 0), M(i, 1), M(i, 2), M(i, 3));
  if (!r.valid) std::fprintf(stderr, "not valid: %s\n", r.message.c_str());  // declined: T is still the estimate
  return r.valid || r.declined ? 0 : 1;
}
