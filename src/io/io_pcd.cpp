// PCD (Point Cloud Library) v0.5-0.7: ascii, binary (row-major records) and binary_compressed (LZF over a
// column-major payload).
#if HDMNET_HAVE_LZF
#include <lzf.h>
#endif

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "hdmnet/core/error.h"
#include "io_formats.h"
#include "pcd_header.h"

#if !HDMNET_HAVE_LZF
// Built without liblzf (HDMNET_TRAIN_ONLY on a machine without it): binary_compressed PCD is refused by name, the
// other encodings work.
namespace {
unsigned lzf_unavailable(const std::string& path) {
  throw hdmnet::FileError(path, "binary_compressed PCD needs liblzf, which this build of hdmnet was made without");
}
}  // namespace
#define lzf_decompress(...) lzf_unavailable(path)
#define lzf_compress(...) lzf_unavailable(path)
#endif

namespace hdmnet::io::detail {

namespace {

PointCloud read_ascii(const std::string& path, std::string_view bytes, const PcdHeader& h) {
  // Column (token) index of each field's first value.
  std::vector<std::size_t> column_field;  // token index -> field index, for messages
  std::vector<std::size_t> first_column(h.fields.size());
  for (std::size_t f = 0; f < h.fields.size(); ++f) {
    first_column[f] = column_field.size();
    for (uint64_t k = 0; k < h.fields[f].count; ++k) column_field.push_back(f);
  }
  const std::size_t values = column_field.size();

  PointCloud cloud;
  const std::size_t remaining = bytes.size() - h.data_offset;
  // A header may claim more points than the data holds; reserve no more than the bytes could hold.
  const std::size_t reserve = static_cast<std::size_t>(std::min<uint64_t>(h.points, remaining / 2 + 1));
  cloud.reserve(reserve, h.intensity >= 0, h.ring >= 0);

  std::vector<std::string_view> tok;
  std::vector<double> v(values);
  std::size_t pos = h.data_offset;
  int line_no = h.data_line;
  std::string_view line;
  uint64_t read = 0;
  while (read < h.points && next_line(bytes, pos, line)) {
    ++line_no;
    split_tokens(line, tok);
    if (tok.empty()) continue;
    if (tok.size() != values)
      throw FileError(path,
                      "expected " + std::to_string(values) + " values (FIELDS: " + join_names(h.fields) + "), found " +
                          std::to_string(tok.size()),
                      line_no);
    for (std::size_t c = 0; c < values; ++c)
      if (!parse_double(tok[c], v[c]))
        throw FileError(
            path, "value " + quote(tok[c]) + " of field " + quote(h.fields[column_field[c]].name) + " is not a number",
            line_no);
    cloud.xyz.emplace_back(static_cast<float>(v[first_column[h.x]]), static_cast<float>(v[first_column[h.y]]),
                           static_cast<float>(v[first_column[h.z]]));
    if (h.intensity >= 0) cloud.intensity.push_back(static_cast<float>(v[first_column[h.intensity]]));
    if (h.ring >= 0) cloud.ring.push_back(to_ring(v[first_column[h.ring]], path, read, line_no));
    ++read;
  }
  if (read < h.points)
    throw FileError(path, "truncated: expected " + std::to_string(h.points) + " points, the data ends after " +
                              std::to_string(read));
  while (next_line(bytes, pos, line)) {
    ++line_no;
    split_tokens(line, tok);
    if (!tok.empty())
      throw FileError(path, "more data lines than the " + std::to_string(h.points) + " points the header declares",
                      line_no);
  }
  return cloud;
}

// binary and binary_compressed differ only in where a field's values lie: at base + i * stride.
PointCloud read_columns(const std::string& path, const char* data, const PcdHeader& h,
                        const std::vector<uint64_t>& base, const std::vector<uint64_t>& stride) {
  const std::size_t n = static_cast<std::size_t>(h.points);
  PointCloud cloud;
  cloud.reserve(n, h.intensity >= 0, h.ring >= 0);
  auto value = [&](int f, std::size_t i) {
    return load_scalar(data + base[f] + i * stride[f], h.fields[f].type, false);
  };
  for (std::size_t i = 0; i < n; ++i) {
    cloud.xyz.emplace_back(static_cast<float>(value(h.x, i)), static_cast<float>(value(h.y, i)),
                           static_cast<float>(value(h.z, i)));
    if (h.intensity >= 0) cloud.intensity.push_back(static_cast<float>(value(h.intensity, i)));
    if (h.ring >= 0) cloud.ring.push_back(to_ring(value(h.ring, i), path, i, 0));
  }
  return cloud;
}

}  // namespace

PointCloud read_pcd(const std::string& path, std::string_view bytes) {
  const PcdHeader h = parse_pcd_header(path, bytes);
  if (h.data == PcdData::kAscii) return read_ascii(path, bytes, h);

  const uint64_t available = bytes.size() - h.data_offset;
  const char* data = bytes.data() + h.data_offset;
  uint64_t need = 0;
  if (mul_overflows(h.points, h.record_bytes, need))
    throw FileError(path, "POINTS " + std::to_string(h.points) + " is implausibly large", h.data_line);
  std::vector<uint64_t> base(h.fields.size()), stride(h.fields.size());

  if (h.data == PcdData::kBinary) {
    if (available < need)
      throw FileError(path, "truncated: " + std::to_string(h.points) + " points of " + std::to_string(h.record_bytes) +
                                " bytes need " + std::to_string(need) + " bytes of data, found " +
                                std::to_string(available) + " (" +
                                std::to_string(h.record_bytes ? available / h.record_bytes : 0) + " whole points)");
    for (std::size_t f = 0; f < h.fields.size(); ++f) {
      base[f] = h.fields[f].offset;
      stride[f] = h.record_bytes;
    }
    return read_columns(path, data, h, base, stride);
  }

  // binary_compressed: uint32 compressed size, uint32 uncompressed size, LZF data (column-major).
  if (available < 8)
    throw FileError(path, "truncated: binary_compressed data needs an 8-byte size header, found " +
                              std::to_string(available) + " bytes");
  const ScalarType u32{ScalarKind::kUInt, 4};
  const auto compressed = static_cast<uint64_t>(load_scalar(data, u32, false));
  const auto uncompressed = static_cast<uint64_t>(load_scalar(data + 4, u32, false));
  if (available - 8 < compressed)
    throw FileError(path, "truncated: the header of the compressed data declares " + std::to_string(compressed) +
                              " bytes, found " + std::to_string(available - 8));
  if (uncompressed != need)
    throw FileError(path, "binary_compressed: uncompressed size " + std::to_string(uncompressed) +
                              " bytes does not match " + std::to_string(h.points) + " points of " +
                              std::to_string(h.record_bytes) + " bytes = " + std::to_string(need));
  // LZF expands at most ~88x (a 3-byte back reference covers 264 bytes): anything beyond is corrupt.
  if (need > compressed * 100 + 100)
    throw FileError(path, "binary_compressed: " + std::to_string(compressed) + " compressed bytes cannot hold " +
                              std::to_string(need) + " bytes (corrupt file)");
  std::string raw(static_cast<std::size_t>(need), '\0');
  if (need > 0) {
    const unsigned got =
        lzf_decompress(data + 8, static_cast<unsigned>(compressed), raw.data(), static_cast<unsigned>(need));
    if (got != need)
      throw FileError(path, "binary_compressed: LZF decompression failed (corrupt data): got " + std::to_string(got) +
                                " of " + std::to_string(need) + " bytes");
  }
  for (std::size_t f = 0; f < h.fields.size(); ++f) {
    base[f] = h.points * h.fields[f].offset;
    stride[f] = h.fields[f].bytes();
  }
  return read_columns(path, raw.data(), h, base, stride);
}

std::string encode_pcd(const std::string& path, const PointCloud& cloud, PcdEncoding encoding) {
  const bool with_i = cloud.has_intensity(), with_r = cloud.has_ring();
  const std::size_t n = cloud.size();
  const std::string count = std::to_string(n);
  std::string out = "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n";
  out += std::string("FIELDS x y z") + (with_i ? " intensity" : "") + (with_r ? " ring" : "") + "\n";
  out += std::string("SIZE 4 4 4") + (with_i ? " 4" : "") + (with_r ? " 2" : "") + "\n";
  out += std::string("TYPE F F F") + (with_i ? " F" : "") + (with_r ? " U" : "") + "\n";
  out += std::string("COUNT 1 1 1") + (with_i ? " 1" : "") + (with_r ? " 1" : "") + "\n";
  out += "WIDTH " + count + "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + count + "\n";

  if (encoding == PcdEncoding::kAscii) {
    out += "DATA ascii\n";
    out.reserve(out.size() + n * 48);
    for (std::size_t i = 0; i < n; ++i) {
      const auto& p = cloud.xyz[i];
      append_float(out, p.x());
      out += ' ';
      append_float(out, p.y());
      out += ' ';
      append_float(out, p.z());
      if (with_i) {
        out += ' ';
        append_float(out, cloud.intensity[i]);
      }
      if (with_r) out += ' ' + std::to_string(cloud.ring[i]);
      out += '\n';
    }
    return out;
  }

  if (encoding == PcdEncoding::kBinary) {
    out += "DATA binary\n";
    out.reserve(out.size() + n * (12 + (with_i ? 4 : 0) + (with_r ? 2 : 0)));
    for (std::size_t i = 0; i < n; ++i) {
      store_scalar(out, cloud.xyz[i].x(), false);
      store_scalar(out, cloud.xyz[i].y(), false);
      store_scalar(out, cloud.xyz[i].z(), false);
      if (with_i) store_scalar(out, cloud.intensity[i], false);
      if (with_r) store_scalar(out, cloud.ring[i], false);
    }
    return out;
  }

  out += "DATA binary_compressed\n";
  std::string columns;
  columns.reserve(n * (12 + (with_i ? 4 : 0) + (with_r ? 2 : 0)));
  for (int axis = 0; axis < 3; ++axis)
    for (std::size_t i = 0; i < n; ++i) store_scalar(columns, cloud.xyz[i][axis], false);
  if (with_i)
    for (std::size_t i = 0; i < n; ++i) store_scalar(columns, cloud.intensity[i], false);
  if (with_r)
    for (std::size_t i = 0; i < n; ++i) store_scalar(columns, cloud.ring[i], false);
  if (columns.size() > std::numeric_limits<uint32_t>::max() / 2)
    throw FileError(path, "too many points for binary_compressed PCD (its sizes are 32-bit)");
  // Incompressible input grows by one control byte per 32 literals; this bound always suffices.
  std::string packed(columns.size() + columns.size() / 16 + 64, '\0');
  unsigned compressed = 0;
  if (!columns.empty()) {
    compressed = lzf_compress(columns.data(), static_cast<unsigned>(columns.size()), packed.data(),
                              static_cast<unsigned>(packed.size()));
    if (compressed == 0) throw FileError(path, "LZF compression failed");
  }
  store_scalar(out, static_cast<uint32_t>(compressed), false);
  store_scalar(out, static_cast<uint32_t>(columns.size()), false);
  out.append(packed.data(), compressed);
  return out;
}

}  // namespace hdmnet::io::detail
