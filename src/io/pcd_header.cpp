// The PCD header: its lines read and checked one keyword at a time, then against each other.
#include "pcd_header.h"

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "hdmnet/core/error.h"

namespace hdmnet::io::detail {

namespace {

std::string upper(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return out;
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

}  // namespace

PcdHeader parse_pcd_header(const std::string& path, std::string_view bytes) {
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

}  // namespace hdmnet::io::detail
