#include "hdmnet/io/transform_io.h"

#include <cstdio>
#include <vector>

#include "hdmnet/core/error.h"
#include "hdmnet/io/atomic_file.h"
#include "text_util.h"

namespace hdmnet::io {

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
    return geometry::orthonormalized(geometry::transform_from_matrix(M, "transform", 1e-4));
  } catch (const Error& e) {
    throw FileError(path, e.what());
  }
}

void write_transform_file(const std::string& path, const Transform& T_target_source, const std::string& comment) {
  if (!T_target_source.matrix().allFinite())
    throw Error("write_transform_file: " + path + ": the transform is not finite");
  std::string text = comment.empty() ? "" : "# " + comment + "\n";
  const auto v = geometry::transform_to_3x4(T_target_source);
  char buf[64];
  for (std::size_t k = 0; k < 12; ++k) {
    std::snprintf(buf, sizeof buf, "%.9f%s", v[k], k % 4 == 3 ? "\n" : " ");
    text += buf;
  }
  write_file_atomically(path, text);
}

}  // namespace hdmnet::io
