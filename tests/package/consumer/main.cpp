// consumer METHOD SRC TGT: registers two scans with any method of the installed hdmnet, prints T_target_source.
#include <cstdio>
#include <string>

#include "hdmnet/core/io.h"
#include "hdmnet/core/preprocess.h"
#include "hdmnet/methods/default_registry.h"

int main(int argc, char** argv) {
  if (argc != 4) return std::fprintf(stderr, "usage: consumer METHOD SRC TGT\n"), 2;
  hdmnet::MethodConfig config;
  if (std::string(argv[1]).rfind("hdmnet", 0) == 0) config.settings["model"] = HDMNET_MODEL;  // the shipped one
  const auto method = hdmnet::default_method_registry().create(argv[1], config);
  const hdmnet::PreparedPair in = hdmnet::prepare_pair(hdmnet::read_point_cloud(argv[2]),
                                                       hdmnet::read_point_cloud(argv[3]), method->preprocessing());
  const hdmnet::RegistrationResult r = method->register_pair(in.source, in.target);
  const Eigen::Matrix4d M = r.T_target_source.matrix();
  for (int i = 0; i < 4; ++i) std::printf("%.9f %.9f %.9f %.9f\n", M(i, 0), M(i, 1), M(i, 2), M(i, 3));
  if (!r.valid) std::fprintf(stderr, "not valid: %s\n", r.message.c_str());  // declined: T is still the estimate
  return r.valid || r.declined ? 0 : 1;
}
