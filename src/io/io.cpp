#include "hdmnet/io/io.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>

#include "hdmnet/core/error.h"
#include "hdmnet/io/atomic_file.h"
#include "io_formats.h"

namespace hdmnet::io {

namespace {

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// The whole file in one read (scans are a few MB; per-point stream reads are far slower).
std::string read_file_bytes(const std::string& path) {
  int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    if (errno == ENOENT) throw FileError(path, "no such file");
    throw FileError(path, std::string("cannot open: ") + std::strerror(errno));
  }
  struct FdCloser {
    int fd;
    ~FdCloser() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) throw FileError(path, std::string("cannot stat: ") + std::strerror(errno));
  if (S_ISDIR(st.st_mode)) throw FileError(path, "is a directory, not a point-cloud file");

  std::string bytes;
  const bool regular = S_ISREG(st.st_mode);
  // One read of the whole size; the loop only continues for a short read (signal, pipe, growing file).
  std::size_t chunk = regular && st.st_size > 0 ? static_cast<std::size_t>(st.st_size) + 1 : std::size_t{1} << 16;
  for (;;) {
    const std::size_t old = bytes.size();
    bytes.resize(old + chunk);
    const ssize_t n = ::read(fd, &bytes[old], chunk);
    if (n < 0) {
      bytes.resize(old);
      if (errno == EINTR) continue;
      throw FileError(path, std::string("cannot read: ") + std::strerror(errno));
    }
    bytes.resize(old + static_cast<std::size_t>(n));
    if (n == 0) break;
    chunk = std::size_t{1} << 16;
  }
  return bytes;
}

void check_record_size(const std::string& path, std::size_t size, std::size_t record, const char* what) {
  if (size % record != 0)
    throw FileError(
        path, "size " + std::to_string(size) + " bytes is not a multiple of " + std::to_string(record) + " " + what);
}

float load_f32(const char* p) {
  return static_cast<float>(detail::load_scalar(p, {detail::ScalarKind::kFloat, 4}, false));
}

PointCloud read_kitti(const std::string& path, std::string_view bytes) {
  check_record_size(path, bytes.size(), 16, "(KITTI .bin: 4 float32 per point); truncated or not a KITTI scan?");
  const std::size_t n = bytes.size() / 16;
  PointCloud cloud;
  cloud.reserve(n, true, false);
  for (std::size_t i = 0; i < n; ++i) {
    const char* p = bytes.data() + 16 * i;
    cloud.xyz.emplace_back(load_f32(p), load_f32(p + 4), load_f32(p + 8));
    cloud.intensity.push_back(load_f32(p + 12));
  }
  return cloud;
}

PointCloud read_nuscenes(const std::string& path, std::string_view bytes) {
  check_record_size(path, bytes.size(), 20,
                    "(nuScenes .pcd.bin: 5 float32 per point: x y z intensity ring); truncated or not a nuScenes "
                    "scan?");
  const std::size_t n = bytes.size() / 20;
  PointCloud cloud;
  cloud.reserve(n, true, true);
  for (std::size_t i = 0; i < n; ++i) {
    const char* p = bytes.data() + 20 * i;
    cloud.xyz.emplace_back(load_f32(p), load_f32(p + 4), load_f32(p + 8));
    cloud.intensity.push_back(load_f32(p + 12));
    cloud.ring.push_back(detail::to_ring(load_f32(p + 16), path, i, 0));
  }
  return cloud;
}

std::string encode_fixed(const PointCloud& cloud, bool with_ring) {
  std::string out;
  out.reserve(cloud.size() * (with_ring ? 20 : 16));
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const auto& p = cloud.xyz[i];
    detail::store_scalar(out, p.x(), false);
    detail::store_scalar(out, p.y(), false);
    detail::store_scalar(out, p.z(), false);
    detail::store_scalar(out, cloud.has_intensity() ? cloud.intensity[i] : 0.0f, false);
    if (with_ring) detail::store_scalar(out, cloud.has_ring() ? static_cast<float>(cloud.ring[i]) : 0.0f, false);
  }
  return out;
}

bool finite_point(const Eigen::Vector3f& p) {
  return std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z());
}

std::string format_value(float v) {
  std::string s;
  detail::append_float(s, v);
  return s;
}

// The same policy and empty check for every format, after parsing.
PointCloud finish_read(PointCloud cloud, const std::string& path, const ReadOptions& options) {
  const std::size_t total = cloud.size();
  const std::size_t bad = count_non_finite(cloud);
  if (bad > 0) {
    if (options.non_finite == NonFinitePolicy::kError) {
      std::size_t first = 0;
      while (finite_point(cloud.xyz[first])) ++first;
      const auto& p = cloud.xyz[first];
      throw FileError(path, std::to_string(bad) + " of " + std::to_string(total) +
                                " points have a non-finite (NaN or infinite) coordinate; the first is point " +
                                std::to_string(first) + " (0-based) at (" + format_value(p.x()) + ", " +
                                format_value(p.y()) + ", " + format_value(p.z()) +
                                "); drop or keep them with the non-finite policy");
    }
    if (options.non_finite == NonFinitePolicy::kDrop) cloud = remove_non_finite(cloud);
  }
  if (cloud.empty() && !options.allow_empty) {
    if (total > 0)
      throw FileError(path, "contains no points after dropping its " + std::to_string(total) + " non-finite points");
    throw FileError(path, "contains no points");
  }
  return cloud;
}

}  // namespace

// ---- shared helpers of the codecs ----

namespace detail {

Attribute attribute_of(std::string_view name) {
  const std::string n = lower(name);
  if (n == "x") return Attribute::kX;
  if (n == "y") return Attribute::kY;
  if (n == "z") return Attribute::kZ;
  if (n == "intensity" || n == "reflectance" || n == "i" || n == "scalar_intensity") return Attribute::kIntensity;
  if (n == "ring" || n == "laser_id") return Attribute::kRing;
  return Attribute::kNone;
}

uint16_t to_ring(double value, const std::string& path, std::size_t point, int line) {
  if (!(value >= 0.0 && value <= 65535.0))
    throw FileError(path,
                    "point " + std::to_string(point) + " has ring " + format_value(static_cast<float>(value)) +
                        ", not a laser index in 0..65535",
                    line);
  return static_cast<uint16_t>(std::lround(value));
}

void split_tokens(std::string_view line, std::vector<std::string_view>& tokens) {
  tokens.clear();
  std::size_t i = 0;
  const std::size_t n = line.size();
  while (i < n) {
    while (i < n && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r' || line[i] == '\v' || line[i] == '\f')) ++i;
    const std::size_t start = i;
    while (i < n && !(line[i] == ' ' || line[i] == '\t' || line[i] == '\r' || line[i] == '\v' || line[i] == '\f')) ++i;
    if (i > start) tokens.push_back(line.substr(start, i - start));
  }
}

bool parse_double(std::string_view token, double& value) {
  if (!token.empty() && token.front() == '+') {
    token.remove_prefix(1);
    if (!token.empty() && (token.front() == '+' || token.front() == '-')) return false;
  }
  if (token.empty()) return false;
  const auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), value);
  return ec == std::errc() && end == token.data() + token.size();
}

bool parse_uint64(std::string_view token, uint64_t& value) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  if (token.empty() || token.front() == '+') return false;
  const auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), value);
  return ec == std::errc() && end == token.data() + token.size();
}

std::string quote(std::string_view token) {
  constexpr std::size_t kMax = 40;
  std::string out = "'";
  for (std::size_t i = 0; i < token.size() && i < kMax; ++i) {
    const unsigned char c = static_cast<unsigned char>(token[i]);
    out.push_back(std::isprint(c) ? static_cast<char>(c) : '?');
  }
  if (token.size() > kMax) out += "...";
  return out + "'";
}

void append_float(std::string& out, float value) {
  char buf[32];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof(buf), value);
  (void)ec;  // 32 bytes always suffice for a float
  out.append(buf, end);
}

bool next_line(std::string_view text, std::size_t& pos, std::string_view& line) {
  if (pos >= text.size()) return false;
  std::size_t end = text.find('\n', pos);
  std::size_t next = end == std::string_view::npos ? text.size() : end + 1;
  if (end == std::string_view::npos) end = text.size();
  line = text.substr(pos, end - pos);
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  pos = next;
  return true;
}

}  // namespace detail

// ---- public API ----

CloudFormat parse_cloud_format(const std::string& name) {
  const std::string n = lower(name);
  if (n == "auto") return CloudFormat::kAuto;
  if (n == "kitti" || n == "bin") return CloudFormat::kKittiBin;
  if (n == "nuscenes" || n == "pcd.bin") return CloudFormat::kNuscenesBin;
  if (n == "pcd") return CloudFormat::kPcd;
  if (n == "ply") return CloudFormat::kPly;
  throw Error("unknown point-cloud format " + detail::quote(name) +
              " (expected auto, kitti (or bin), nuscenes (or pcd.bin), pcd or ply)");
}

const char* cloud_format_name(CloudFormat format) {
  switch (format) {
    case CloudFormat::kAuto:
      return "auto";
    case CloudFormat::kKittiBin:
      return "kitti";
    case CloudFormat::kNuscenesBin:
      return "nuscenes";
    case CloudFormat::kPcd:
      return "pcd";
    case CloudFormat::kPly:
      return "ply";
  }
  return "unknown";
}

CloudFormat format_from_path(const std::string& path) {
  const std::string p = lower(path);
  // .pcd.bin before .bin: nuScenes files would otherwise be taken for KITTI scans.
  if (ends_with(p, ".pcd.bin")) return CloudFormat::kNuscenesBin;
  if (ends_with(p, ".bin")) return CloudFormat::kKittiBin;
  if (ends_with(p, ".pcd")) return CloudFormat::kPcd;
  if (ends_with(p, ".ply")) return CloudFormat::kPly;
  throw FileError(path,
                  "unknown point-cloud extension (known: .bin (KITTI), .pcd.bin (nuScenes), .pcd, .ply); "
                  "give the format explicitly");
}

PointCloud read_point_cloud(const std::string& path, const ReadOptions& options) {
  const CloudFormat format = options.format == CloudFormat::kAuto ? format_from_path(path) : options.format;
  const std::string bytes = read_file_bytes(path);
  PointCloud cloud;
  switch (format) {
    case CloudFormat::kKittiBin:
      cloud = read_kitti(path, bytes);
      break;
    case CloudFormat::kNuscenesBin:
      cloud = read_nuscenes(path, bytes);
      break;
    case CloudFormat::kPcd:
      cloud = detail::read_pcd(path, bytes);
      break;
    case CloudFormat::kPly:
      cloud = detail::read_ply(path, bytes);
      break;
    case CloudFormat::kAuto:
      break;  // resolved above
  }
  return finish_read(std::move(cloud), path, options);
}

void write_point_cloud(const std::string& path, const PointCloud& cloud, const WriteOptions& options) {
  const CloudFormat format = options.format == CloudFormat::kAuto ? format_from_path(path) : options.format;
  try {
    cloud.check_consistent("cloud");
  } catch (const Error& e) {
    throw FileError(path, std::string("cannot write an inconsistent ") + e.what());
  }
  std::string bytes;
  switch (format) {
    case CloudFormat::kKittiBin:
      bytes = encode_fixed(cloud, false);
      break;
    case CloudFormat::kNuscenesBin:
      bytes = encode_fixed(cloud, true);
      break;
    case CloudFormat::kPcd:
      bytes = detail::encode_pcd(path, cloud, options.pcd_encoding);
      break;
    case CloudFormat::kPly:
      bytes = detail::encode_ply(path, cloud, options.ply_encoding);
      break;
    case CloudFormat::kAuto:
      break;
  }
  AtomicFile file(path);
  file.stream().write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  file.commit();
}

}  // namespace hdmnet::io
