#include "hdmnet/core/transform_io.h"

#include <vector>

#include "hdmnet/core/error.h"
#include "text_util.h"

namespace hdmnet {

Transform read_transform_file(const std::string& path) {
  auto in = detail::open_text(path);
  std::vector<double> v;
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    for (const auto& token : detail::split_ws(line)) v.push_back(detail::parse_double(token, path, n));
  }
  if (v.size() != 16 && v.size() != 12)
    throw FileError(
        path, "a transform needs 16 numbers (4x4) or 12 (3x4 row-major [R | t]), got " + std::to_string(v.size()));
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  for (std::size_t k = 0; k < v.size(); ++k) M(static_cast<int>(k / 4), static_cast<int>(k % 4)) = v[k];
  try {
    return orthonormalized(transform_from_matrix(M, "transform", 1e-4));
  } catch (const Error& e) {
    throw FileError(path, e.what());
  }
}

}  // namespace hdmnet
