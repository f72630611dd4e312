// Private to the I/O code: the PCD and PLY codecs (in-memory bytes <-> PointCloud) and the helpers they share.
// Readers return the cloud as stored; io.cpp applies the non-finite policy and the empty check to every format.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "hdmnet/geometry/point_cloud.h"
#include "hdmnet/io/io.h"

namespace hdmnet::io::detail {

// `path` only names the file in error messages (FileError).
PointCloud read_pcd(const std::string& path, std::string_view bytes);
std::string encode_pcd(const std::string& path, const PointCloud& cloud, PcdEncoding encoding);
PointCloud read_ply(const std::string& path, std::string_view bytes);
std::string encode_ply(const std::string& path, const PointCloud& cloud, PlyEncoding encoding);

// ---- shared helpers (defined in io.cpp) ----

/// A numeric field of a PCD record or a PLY property.
enum class ScalarKind { kInt, kUInt, kFloat };
struct ScalarType {
  ScalarKind kind = ScalarKind::kFloat;
  int size = 4;  // bytes: 1, 2, 4 or 8
};

/// Reads one value stored at `p` (unaligned) in the given byte order.
inline double load_scalar(const char* p, ScalarType type, bool big_endian) {
  unsigned char b[8];
  std::memcpy(b, p, static_cast<std::size_t>(type.size));
  constexpr bool host_big = __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__;
  if (big_endian != host_big)
    for (int i = 0; i < type.size / 2; ++i) std::swap(b[i], b[type.size - 1 - i]);
  switch (type.kind) {
    case ScalarKind::kFloat:
      if (type.size == 4) {
        float v;
        std::memcpy(&v, b, 4);
        return v;
      } else {
        double v;
        std::memcpy(&v, b, 8);
        return v;
      }
    case ScalarKind::kInt:
      switch (type.size) {
        case 1: {
          int8_t v;
          std::memcpy(&v, b, 1);
          return v;
        }
        case 2: {
          int16_t v;
          std::memcpy(&v, b, 2);
          return v;
        }
        case 4: {
          int32_t v;
          std::memcpy(&v, b, 4);
          return v;
        }
        default: {
          int64_t v;
          std::memcpy(&v, b, 8);
          return static_cast<double>(v);
        }
      }
    case ScalarKind::kUInt:
      switch (type.size) {
        case 1: {
          uint8_t v;
          std::memcpy(&v, b, 1);
          return v;
        }
        case 2: {
          uint16_t v;
          std::memcpy(&v, b, 2);
          return v;
        }
        case 4: {
          uint32_t v;
          std::memcpy(&v, b, 4);
          return v;
        }
        default: {
          uint64_t v;
          std::memcpy(&v, b, 8);
          return static_cast<double>(v);
        }
      }
  }
  return 0.0;
}

/// Appends the bytes of `value` in the given byte order.
template <typename T>
void store_scalar(std::string& out, T value, bool big_endian) {
  char b[sizeof(T)];
  std::memcpy(b, &value, sizeof(T));
  constexpr bool host_big = __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__;
  if (big_endian != host_big)
    for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
  out.append(b, sizeof(T));
}

/// Which attribute a PCD field / PLY property name stands for (case-insensitive): x, y, z; intensity,
/// reflectance, i, scalar_intensity; ring, laser_id.
enum class Attribute { kNone, kX, kY, kZ, kIntensity, kRing };
Attribute attribute_of(std::string_view name);

/// A ring value read from any numeric type; throws FileError when it is not in 0..65535.
uint16_t to_ring(double value, const std::string& path, std::size_t point, int line);

/// Whitespace-separated tokens of one line.
void split_tokens(std::string_view line, std::vector<std::string_view>& tokens);
/// Strict parses of a whole token (a leading '+' accepted; "nan"/"inf" accepted for doubles).
bool parse_double(std::string_view token, double& value);
bool parse_uint64(std::string_view token, uint64_t& value);
/// The token for a message: truncated, non-printable bytes replaced, in quotes.
std::string quote(std::string_view token);

/// Shortest text that reads back as exactly the same float.
void append_float(std::string& out, float value);

/// The next line of `text` from `pos` (without "\n" or "\r\n"); advances `pos`; false at the end.
bool next_line(std::string_view text, std::size_t& pos, std::string_view& line);

}  // namespace hdmnet::io::detail
