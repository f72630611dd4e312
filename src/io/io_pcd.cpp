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

std::string upper(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return out;
}

std::string join_names(const std::vector<PcdField>& fields) {
  std::string out;
  for (const auto& f : fields) out += (out.empty() ? "" : " ") + f.name;
  return out;
}

bool mul_overflows(uint64_t a, uint64_t b, uint64_t& out) {
  if (a != 0 && b > std::numeric_limits<uint64_t>::max() / a) return true;
  out = a * b;
  return false;
}

// The header's lines as written, each keyword's values and the line it came from (0: absent), before they are
// checked against each other.
struct RawHeader {
  std::vector<std::string> names;
  std::vector<uint64_t> sizes, counts;
  std::vector<char> types;
  uint64_t width = 0, height = 1, points = 0;
  double version = 0.7;
  int version_line = 0, fields_line = 0, size_line = 0, type_line = 0, count_line = 0, width_line = 0, height_line = 0,
      viewpoint_line = 0, points_line = 0;
  PcdData data = PcdData::kBinary;
  std::size_t data_offset = 0;
  int data_line = 0;  // 0: no DATA line yet
};

// One header line: its keyword and tokens, checked as the keyword requires, into a RawHeader.
struct HeaderLine {
  const std::string& path;
  const std::vector<std::string_view>& tok;
  std::string kw;
  int line_no;

  void once(int& seen) const {
    if (seen)
      throw FileError(path, "duplicate " + kw + " line (the first is line " + std::to_string(seen) + ")", line_no);
    seen = line_no;
  }
  uint64_t one_uint() const {
    uint64_t v = 0;
    if (tok.size() != 2 || !parse_uint64(tok[1], v))
      throw FileError(
          path,
          kw + " needs one non-negative integer, got " + (tok.size() > 1 ? quote(tok[1]) : std::string("nothing")),
          line_no);
    return v;
  }
  void list_of_uints(std::vector<uint64_t>& out, uint64_t min_value) const {
    out.clear();
    for (std::size_t i = 1; i < tok.size(); ++i) {
      uint64_t v = 0;
      if (!parse_uint64(tok[i], v) || v < min_value)
        throw FileError(path,
                        kw + " entry " + std::to_string(i) + " is " + quote(tok[i]) +
                            ", not an integer >= " + std::to_string(min_value),
                        line_no);
      out.push_back(v);
    }
  }
  void version(RawHeader& r) const {
    once(r.version_line);
    const std::string_view v = tok.size() > 1 ? tok[1] : std::string_view();
    if (tok.size() == 2 && (v == "0.7" || v == ".7"))
      r.version = 0.7;
    else if (tok.size() == 2 && (v == "0.6" || v == ".6"))
      r.version = 0.6;
    else if (tok.size() == 2 && (v == "0.5" || v == ".5"))
      r.version = 0.5;
    else
      throw FileError(path, "unsupported PCD VERSION " + quote(v) + " (expected 0.5, 0.6 or 0.7)", line_no);
  }
  void size(RawHeader& r) const {
    once(r.size_line);
    list_of_uints(r.sizes, 1);
    for (std::size_t i = 0; i < r.sizes.size(); ++i)
      if (r.sizes[i] != 1 && r.sizes[i] != 2 && r.sizes[i] != 4 && r.sizes[i] != 8)
        throw FileError(
            path, "SIZE entry " + std::to_string(i + 1) + " is " + std::to_string(r.sizes[i]) + ", not 1, 2, 4 or 8",
            line_no);
  }
  void type(RawHeader& r) const {
    once(r.type_line);
    r.types.clear();
    for (std::size_t i = 1; i < tok.size(); ++i) {
      const char c = tok[i].size() == 1 ? static_cast<char>(std::toupper(static_cast<unsigned char>(tok[i][0]))) : 0;
      if (c != 'I' && c != 'U' && c != 'F')
        throw FileError(path, "TYPE entry " + std::to_string(i) + " is " + quote(tok[i]) + ", not I, U or F", line_no);
      r.types.push_back(c);
    }
  }
  void viewpoint(RawHeader& r) const {
    // The sensor pose is not part of PointCloud; validated, then ignored.
    once(r.viewpoint_line);
    double v = 0;
    bool ok = tok.size() == 8;
    for (std::size_t i = 1; ok && i < tok.size(); ++i) ok = parse_double(tok[i], v);
    if (!ok) throw FileError(path, "VIEWPOINT needs 7 numbers (tx ty tz qw qx qy qz)", line_no);
  }
  void data(RawHeader& r, std::size_t next_byte) const {
    const std::string_view enc = tok.size() > 1 ? tok[1] : std::string_view();
    if (tok.size() == 2 && enc == "ascii")
      r.data = PcdData::kAscii;
    else if (tok.size() == 2 && enc == "binary")
      r.data = PcdData::kBinary;
    else if (tok.size() == 2 && enc == "binary_compressed")
      r.data = PcdData::kCompressed;
    else
      throw FileError(path, "unknown DATA encoding " + quote(enc) + " (expected ascii, binary or binary_compressed)",
                      line_no);
    r.data_offset = next_byte;
    r.data_line = line_no;
  }
  void read_into(RawHeader& r, std::size_t next_byte) const {
    if (kw == "VERSION") {
      version(r);
    } else if (kw == "FIELDS" || kw == "COLUMNS") {
      once(r.fields_line);
      if (tok.size() < 2) throw FileError(path, kw + " lists no fields", line_no);
      for (std::size_t i = 1; i < tok.size(); ++i) r.names.emplace_back(tok[i]);
    } else if (kw == "SIZE") {
      size(r);
    } else if (kw == "TYPE") {
      type(r);
    } else if (kw == "COUNT") {
      once(r.count_line);
      list_of_uints(r.counts, 1);
    } else if (kw == "WIDTH") {
      once(r.width_line);
      r.width = one_uint();
    } else if (kw == "HEIGHT") {
      once(r.height_line);
      r.height = one_uint();
    } else if (kw == "POINTS") {
      once(r.points_line);
      r.points = one_uint();
    } else if (kw == "VIEWPOINT") {
      viewpoint(r);
    } else if (kw == "DATA") {
      data(r, next_byte);
    } else {
      throw FileError(
          path, "unknown PCD header line starting with " + quote(tok[0]) + (line_no == 1 ? " (not a PCD file?)" : ""),
          line_no);
    }
  }
};

// The header's lines up to and including DATA.
RawHeader read_header_lines(const std::string& path, std::string_view bytes) {
  RawHeader r;
  std::vector<std::string_view> tok;
  std::size_t pos = 0;
  int line_no = 0;
  std::string_view line;
  while (!r.data_line && next_line(bytes, pos, line)) {
    ++line_no;
    split_tokens(line, tok);
    if (tok.empty() || tok[0].front() == '#') continue;
    HeaderLine{path, tok, upper(tok[0]), line_no}.read_into(r, pos);
  }
  if (!r.data_line) throw FileError(path, "the header ends without a DATA line (not a PCD file?)", line_no);
  if (!r.fields_line) throw FileError(path, "the header has no FIELDS line", r.data_line);
  return r;
}

// The fields' types, counts and offsets in a record. Entry counts are checked against FIELDS here, so SIZE / TYPE /
// COUNT may come in any order; PCD before 0.7 may omit SIZE and TYPE, which PCL reads as float32.
void lay_out_fields(const std::string& path, RawHeader& r, PcdHeader& h) {
  const std::size_t nf = r.names.size();
  auto check_entries = [&](const char* kw, std::size_t n, int at) {
    if (n != nf)
      throw FileError(
          path, std::string(kw) + " has " + std::to_string(n) + " entries but FIELDS has " + std::to_string(nf), at);
  };
  if (r.size_line)
    check_entries("SIZE", r.sizes.size(), r.size_line);
  else if (r.version < 0.7)
    r.sizes.assign(nf, 4);
  else
    throw FileError(path, "the header has no SIZE line", r.data_line);
  if (r.type_line)
    check_entries("TYPE", r.types.size(), r.type_line);
  else if (r.version < 0.7)
    r.types.assign(nf, 'F');
  else
    throw FileError(path, "the header has no TYPE line", r.data_line);
  if (r.count_line)
    check_entries("COUNT", r.counts.size(), r.count_line);
  else
    r.counts.assign(nf, 1);

  uint64_t offset = 0;
  for (std::size_t i = 0; i < nf; ++i) {
    PcdField f;
    f.name = r.names[i];
    f.type.size = static_cast<int>(r.sizes[i]);
    f.type.kind = r.types[i] == 'F' ? ScalarKind::kFloat : r.types[i] == 'I' ? ScalarKind::kInt : ScalarKind::kUInt;
    if (f.type.kind == ScalarKind::kFloat && f.type.size != 4 && f.type.size != 8)
      throw FileError(
          path,
          "field " + quote(f.name) + " has TYPE F with SIZE " + std::to_string(f.type.size) + " (F needs SIZE 4 or 8)",
          r.type_line ? r.type_line : r.size_line);
    f.count = r.counts[i];
    if (f.count > kMaxRecordBytes)
      throw FileError(path, "field " + quote(f.name) + " has an implausible COUNT " + std::to_string(f.count),
                      r.count_line);
    f.offset = offset;
    offset += f.bytes();
    if (offset > kMaxRecordBytes)
      throw FileError(path, "records of more than " + std::to_string(kMaxRecordBytes) + " bytes are implausible",
                      r.count_line ? r.count_line : r.size_line);
    h.fields.push_back(std::move(f));
  }
  h.record_bytes = offset;
}

// WIDTH * HEIGHT, which POINTS (when given) must equal; WIDTH defaults to POINTS.
uint64_t point_count(const std::string& path, const RawHeader& r) {
  if (!r.width_line && !r.points_line) throw FileError(path, "the header has neither WIDTH nor POINTS", r.data_line);
  uint64_t width = r.width;
  if (!r.width_line) {
    if (r.height_line) throw FileError(path, "HEIGHT is given but WIDTH is not", r.height_line);
    width = r.points;
  }
  uint64_t wh = 0;
  if (mul_overflows(width, r.height, wh))
    throw FileError(path, "WIDTH * HEIGHT overflows", r.height_line ? r.height_line : r.width_line);
  if (r.points_line && r.points != wh)
    throw FileError(path,
                    "POINTS " + std::to_string(r.points) + " does not match WIDTH * HEIGHT = " + std::to_string(width) +
                        " * " + std::to_string(r.height) + " = " + std::to_string(wh),
                    r.points_line);
  return wh;
}

// The fields that hold x, y, z, intensity and ring: the first of each name, single-valued (x, y and z must be).
void find_attributes(const std::string& path, const RawHeader& r, PcdHeader& h) {
  for (std::size_t i = 0; i < h.fields.size(); ++i) {
    const PcdField& f = h.fields[i];
    const Attribute a = attribute_of(f.name);
    int* slot = a == Attribute::kX           ? &h.x
                : a == Attribute::kY         ? &h.y
                : a == Attribute::kZ         ? &h.z
                : a == Attribute::kIntensity ? &h.intensity
                : a == Attribute::kRing      ? &h.ring
                                             : nullptr;
    if (!slot || *slot >= 0) continue;  // unknown fields and later duplicates are skipped
    if (f.count != 1) {
      if (a == Attribute::kX || a == Attribute::kY || a == Attribute::kZ)
        throw FileError(
            path,
            "field " + quote(f.name) + " has COUNT " + std::to_string(f.count) + "; x, y and z must be single values",
            r.count_line);
      continue;  // a multi-valued intensity/ring is not one we understand: skip it
    }
    *slot = static_cast<int>(i);
  }
  for (auto [idx, name] : {std::pair{h.x, "x"}, std::pair{h.y, "y"}, std::pair{h.z, "z"}})
    if (idx < 0)
      throw FileError(path, std::string("has no '") + name + "' field (FIELDS: " + join_names(h.fields) + ")",
                      r.fields_line);
}

PcdHeader parse_header(const std::string& path, std::string_view bytes) {
  if (bytes.empty()) throw FileError(path, "is empty (0 bytes): no PCD header");
  RawHeader r = read_header_lines(path, bytes);
  PcdHeader h;
  h.data = r.data;
  h.data_offset = r.data_offset;
  h.data_line = r.data_line;
  lay_out_fields(path, r, h);
  h.points = point_count(path, r);
  find_attributes(path, r, h);
  return h;
}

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
  const PcdHeader h = parse_header(path, bytes);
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
