// Private to the I/O code: a PCD file's header (PCL's v0.5-0.7 format), parsed and checked, and the layout of its
// records that the readers use.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "io_formats.h"

namespace hdmnet::io::detail {

constexpr uint64_t kMaxRecordBytes = uint64_t{1} << 24;  // far above any real point type; guards overflow

enum class PcdData { kAscii, kBinary, kCompressed };

struct PcdField {
  std::string name;
  ScalarType type;
  uint64_t count = 1;
  uint64_t offset = 0;  // bytes from the start of a record
  uint64_t bytes() const { return count * static_cast<uint64_t>(type.size); }
};

struct PcdHeader {
  std::vector<PcdField> fields;
  uint64_t points = 0;
  PcdData data = PcdData::kBinary;
  std::size_t data_offset = 0;  // first byte after the DATA line
  int data_line = 0;
  uint64_t record_bytes = 0;
  // Field indices of the attributes; -1 when absent.
  int x = -1, y = -1, z = -1, intensity = -1, ring = -1;
};

inline std::string join_names(const std::vector<PcdField>& fields) {
  std::string out;
  for (const auto& f : fields) out += (out.empty() ? "" : " ") + f.name;
  return out;
}

inline bool mul_overflows(uint64_t a, uint64_t b, uint64_t& out) {
  if (a != 0 && b > std::numeric_limits<uint64_t>::max() / a) return true;
  out = a * b;
  return false;
}

/// The header up to and including its DATA line, checked: fields, sizes, types, counts, points and the
/// attributes' fields. Throws FileError naming `path` and the line.
PcdHeader parse_pcd_header(const std::string& path, std::string_view bytes);

}  // namespace hdmnet::io::detail
