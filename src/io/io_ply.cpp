// PLY (Stanford polygon format): ascii, binary_little_endian, binary_big_endian. Reads the "vertex" element;
// other elements before it are skipped, those after it are not read.
#include <algorithm>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "hdmnet/core/error.h"
#include "io_formats.h"

namespace hdmnet::io::detail {

namespace {

enum class PlyData { kAscii, kLittle, kBig };

struct PlyProperty {
  std::string name;
  ScalarType type;  // the value type (of the items, for a list)
  bool is_list = false;
  ScalarType count_type;  // lists only
};

struct PlyElement {
  std::string name;
  uint64_t count = 0;
  int line = 0;
  std::vector<PlyProperty> properties;
};

struct PlyHeader {
  PlyData data = PlyData::kAscii;
  std::vector<PlyElement> elements;
  std::size_t body_offset = 0;
  int end_line = 0;
};

bool scalar_type_of(std::string_view name, ScalarType& t) {
  struct Entry {
    const char* a;
    const char* b;
    ScalarKind kind;
    int size;
  };
  static const Entry kTypes[] = {
      {"char", "int8", ScalarKind::kInt, 1},       {"uchar", "uint8", ScalarKind::kUInt, 1},
      {"short", "int16", ScalarKind::kInt, 2},     {"ushort", "uint16", ScalarKind::kUInt, 2},
      {"int", "int32", ScalarKind::kInt, 4},       {"uint", "uint32", ScalarKind::kUInt, 4},
      {"float", "float32", ScalarKind::kFloat, 4}, {"double", "float64", ScalarKind::kFloat, 8},
  };
  for (const Entry& e : kTypes)
    if (name == e.a || name == e.b) {
      t = {e.kind, e.size};
      return true;
    }
  return false;
}

PlyHeader parse_header(const std::string& path, std::string_view bytes) {
  if (bytes.empty()) throw FileError(path, "is empty (0 bytes): no PLY header");
  PlyHeader h;
  std::vector<std::string_view> tok;
  std::size_t pos = 0;
  int line_no = 0;
  std::string_view line;
  int format_line = 0;
  bool ended = false;
  while (!ended && next_line(bytes, pos, line)) {
    ++line_no;
    split_tokens(line, tok);
    if (line_no == 1) {
      if (tok.size() != 1 || tok[0] != "ply")
        throw FileError(path, "the first line is " + quote(line) + ", not 'ply' (not a PLY file?)", line_no);
      continue;
    }
    if (tok.empty()) continue;
    const std::string_view kw = tok[0];
    if (kw == "comment" || kw == "obj_info") continue;
    if (kw == "format") {
      if (format_line)
        throw FileError(path, "duplicate format line (the first is line " + std::to_string(format_line) + ")", line_no);
      format_line = line_no;
      const std::string_view enc = tok.size() > 1 ? tok[1] : std::string_view();
      if (enc == "ascii")
        h.data = PlyData::kAscii;
      else if (enc == "binary_little_endian")
        h.data = PlyData::kLittle;
      else if (enc == "binary_big_endian")
        h.data = PlyData::kBig;
      else
        throw FileError(
            path, "unknown PLY format " + quote(enc) + " (expected ascii, binary_little_endian or binary_big_endian)",
            line_no);
      if (tok.size() != 3 || tok[2] != "1.0")
        throw FileError(path, "the format line must read 'format " + std::string(enc) + " 1.0', got " + quote(line),
                        line_no);
    } else if (kw == "element") {
      PlyElement e;
      if (tok.size() != 3 || !parse_uint64(tok[2], e.count))
        throw FileError(path, "an element line must read 'element <name> <count>', got " + quote(line), line_no);
      e.name = std::string(tok[1]);
      e.line = line_no;
      h.elements.push_back(std::move(e));
    } else if (kw == "property") {
      if (h.elements.empty()) throw FileError(path, "a property line before any element line", line_no);
      PlyProperty p;
      if (tok.size() == 5 && tok[1] == "list") {
        p.is_list = true;
        if (!scalar_type_of(tok[2], p.count_type))
          throw FileError(path, "unknown list count type " + quote(tok[2]), line_no);
        if (p.count_type.kind == ScalarKind::kFloat)
          throw FileError(path, "list count type " + quote(tok[2]) + " is not an integer type", line_no);
        if (!scalar_type_of(tok[3], p.type)) throw FileError(path, "unknown list item type " + quote(tok[3]), line_no);
        p.name = std::string(tok[4]);
      } else if (tok.size() == 3 && tok[1] != "list") {
        if (!scalar_type_of(tok[1], p.type)) throw FileError(path, "unknown property type " + quote(tok[1]), line_no);
        p.name = std::string(tok[2]);
      } else {
        throw FileError(path,
                        "a property line must read 'property <type> <name>' or 'property list <count type> "
                        "<item type> <name>', got " +
                            quote(line),
                        line_no);
      }
      h.elements.back().properties.push_back(std::move(p));
    } else if (kw == "end_header") {
      ended = true;
      h.body_offset = pos;
      h.end_line = line_no;
    } else {
      throw FileError(path, "unknown PLY header keyword " + quote(kw), line_no);
    }
  }
  if (!ended) throw FileError(path, "the header ends without an end_header line", line_no);
  if (!format_line) throw FileError(path, "the header has no format line", h.end_line);
  return h;
}

// Property indices of the attributes in the vertex element; -1 when absent.
struct VertexLayout {
  int x = -1, y = -1, z = -1, intensity = -1, ring = -1;
};

VertexLayout vertex_layout(const std::string& path, const PlyElement& v) {
  VertexLayout l;
  for (std::size_t i = 0; i < v.properties.size(); ++i) {
    const PlyProperty& p = v.properties[i];
    const Attribute a = attribute_of(p.name);
    int* slot = a == Attribute::kX           ? &l.x
                : a == Attribute::kY         ? &l.y
                : a == Attribute::kZ         ? &l.z
                : a == Attribute::kIntensity ? &l.intensity
                : a == Attribute::kRing      ? &l.ring
                                             : nullptr;
    if (!slot || *slot >= 0) continue;
    if (p.is_list) {
      if (a == Attribute::kX || a == Attribute::kY || a == Attribute::kZ)
        throw FileError(path, "vertex property " + quote(p.name) + " is a list; x, y and z must be scalars", v.line);
      continue;
    }
    *slot = static_cast<int>(i);
  }
  for (auto [idx, name] : {std::pair{l.x, "x"}, std::pair{l.y, "y"}, std::pair{l.z, "z"}})
    if (idx < 0) throw FileError(path, std::string("the vertex element has no '") + name + "' property", v.line);
  return l;
}

std::string instances(const PlyElement& e) { return e.name == "vertex" ? "vertices" : "'" + e.name + "' elements"; }

[[noreturn]] void truncated(const std::string& path, const PlyElement& e, uint64_t done, int line = 0) {
  throw FileError(path,
                  "truncated: expected " + std::to_string(e.count) + " " + instances(e) + ", file ends after " +
                      std::to_string(done),
                  line);
}

void store_vertex(PointCloud& cloud, const VertexLayout& l, const std::vector<double>& values, const std::string& path,
                  std::size_t i, int line) {
  cloud.xyz.emplace_back(static_cast<float>(values[l.x]), static_cast<float>(values[l.y]),
                         static_cast<float>(values[l.z]));
  if (l.intensity >= 0) cloud.intensity.push_back(static_cast<float>(values[l.intensity]));
  if (l.ring >= 0) cloud.ring.push_back(to_ring(values[l.ring], path, i, line));
}

PointCloud read_ascii(const std::string& path, std::string_view bytes, const PlyHeader& h, std::size_t vi,
                      const VertexLayout& l) {
  PointCloud cloud;
  const PlyElement& vertex = h.elements[vi];
  const std::size_t remaining = bytes.size() - h.body_offset;
  cloud.reserve(static_cast<std::size_t>(std::min<uint64_t>(vertex.count, remaining / 2 + 1)), l.intensity >= 0,
                l.ring >= 0);
  std::vector<std::string_view> tok;
  std::vector<double> values(vertex.properties.size());
  std::size_t pos = h.body_offset;
  int line_no = h.end_line;
  std::string_view line;
  // One element instance per line, as every PLY writer does.
  for (std::size_t e = 0; e <= vi; ++e) {
    const PlyElement& el = h.elements[e];
    for (uint64_t k = 0; k < el.count; ++k) {
      do {
        if (!next_line(bytes, pos, line)) truncated(path, el, k);
        ++line_no;
        split_tokens(line, tok);
      } while (tok.empty());
      std::size_t t = 0;
      for (std::size_t pi = 0; pi < el.properties.size(); ++pi) {
        const PlyProperty& p = el.properties[pi];
        auto need = [&](uint64_t n) {
          if (tok.size() - t < n)
            throw FileError(path,
                            "too few values: " + std::to_string(tok.size()) + " on the line, property " +
                                quote(p.name) + " of " + el.name + " " + std::to_string(k) + " is missing",
                            line_no);
        };
        double v = 0;
        if (p.is_list) {
          need(1);
          uint64_t n = 0;
          if (!parse_uint64(tok[t], n))
            throw FileError(
                path,
                "list length " + quote(tok[t]) + " of property " + quote(p.name) + " is not a non-negative integer",
                line_no);
          ++t;
          need(n);
          t += static_cast<std::size_t>(n);
          continue;
        }
        need(1);
        if (!parse_double(tok[t], v))
          throw FileError(path, "value " + quote(tok[t]) + " of property " + quote(p.name) + " is not a number",
                          line_no);
        ++t;
        if (e == vi) values[pi] = v;
      }
      if (t != tok.size())
        throw FileError(path,
                        std::to_string(tok.size()) + " values on the line but " + el.name + " " + std::to_string(k) +
                            " has " + std::to_string(t),
                        line_no);
      if (e == vi) store_vertex(cloud, l, values, path, static_cast<std::size_t>(k), line_no);
    }
  }
  return cloud;
}

PointCloud read_binary(const std::string& path, std::string_view bytes, const PlyHeader& h, std::size_t vi,
                       const VertexLayout& l) {
  const bool big = h.data == PlyData::kBig;
  const char* p = bytes.data() + h.body_offset;
  const char* const end = bytes.data() + bytes.size();
  const PlyElement& vertex = h.elements[vi];
  PointCloud cloud;
  cloud.reserve(static_cast<std::size_t>(std::min<uint64_t>(vertex.count, static_cast<uint64_t>(end - p))),
                l.intensity >= 0, l.ring >= 0);
  std::vector<double> values(vertex.properties.size());
  for (std::size_t e = 0; e <= vi; ++e) {
    const PlyElement& el = h.elements[e];
    for (uint64_t k = 0; k < el.count; ++k) {
      for (std::size_t pi = 0; pi < el.properties.size(); ++pi) {
        const PlyProperty& prop = el.properties[pi];
        if (prop.is_list) {
          if (end - p < prop.count_type.size) truncated(path, el, k);
          const double n = load_scalar(p, prop.count_type, big);
          if (n < 0)
            throw FileError(path, "negative list length " + std::to_string(static_cast<long long>(n)) +
                                      " of property " + quote(prop.name) + " in " + el.name + " " + std::to_string(k));
          p += prop.count_type.size;
          // n <= 2^32 here, so the product cannot overflow.
          const auto skip = static_cast<uint64_t>(n) * static_cast<uint64_t>(prop.type.size);
          if (static_cast<uint64_t>(end - p) < skip) truncated(path, el, k);
          p += skip;
          continue;
        }
        if (end - p < prop.type.size) truncated(path, el, k);
        if (e == vi) values[pi] = load_scalar(p, prop.type, big);
        p += prop.type.size;
      }
      if (e == vi) store_vertex(cloud, l, values, path, static_cast<std::size_t>(k), 0);
    }
  }
  return cloud;
}

void append_vertex_ascii(std::string& out, const PointCloud& cloud, std::size_t i) {
  const auto& q = cloud.xyz[i];
  append_float(out, q.x());
  out += ' ';
  append_float(out, q.y());
  out += ' ';
  append_float(out, q.z());
  if (cloud.has_intensity()) {
    out += ' ';
    append_float(out, cloud.intensity[i]);
  }
  if (cloud.has_ring()) out += ' ' + std::to_string(cloud.ring[i]);
  out += '\n';
}

}  // namespace

PointCloud read_ply(const std::string& path, std::string_view bytes) {
  const PlyHeader h = parse_header(path, bytes);
  std::size_t vi = 0;
  while (vi < h.elements.size() && h.elements[vi].name != "vertex") ++vi;
  if (vi == h.elements.size()) throw FileError(path, "the header has no 'vertex' element", h.end_line);
  const VertexLayout l = vertex_layout(path, h.elements[vi]);
  return h.data == PlyData::kAscii ? read_ascii(path, bytes, h, vi, l) : read_binary(path, bytes, h, vi, l);
}

std::string encode_ply(const std::string& /*path*/, const PointCloud& cloud, PlyEncoding encoding) {
  const bool with_i = cloud.has_intensity(), with_r = cloud.has_ring();
  const std::size_t n = cloud.size();
  const bool big = encoding == PlyEncoding::kBinaryBigEndian;
  std::string out = "ply\nformat ";
  out += encoding == PlyEncoding::kAscii ? "ascii" : big ? "binary_big_endian" : "binary_little_endian";
  out += " 1.0\ncomment written by hdmnet\nelement vertex " + std::to_string(n) +
         "\nproperty float x\nproperty float y\nproperty float z\n";
  if (with_i) out += "property float intensity\n";
  if (with_r) out += "property ushort ring\n";
  out += "end_header\n";
  if (encoding == PlyEncoding::kAscii) {
    out.reserve(out.size() + n * 48);
    for (std::size_t i = 0; i < n; ++i) append_vertex_ascii(out, cloud, i);
    return out;
  }
  out.reserve(out.size() + n * (12 + (with_i ? 4 : 0) + (with_r ? 2 : 0)));
  for (std::size_t i = 0; i < n; ++i) {
    store_scalar(out, cloud.xyz[i].x(), big);
    store_scalar(out, cloud.xyz[i].y(), big);
    store_scalar(out, cloud.xyz[i].z(), big);
    if (with_i) store_scalar(out, cloud.intensity[i], big);
    if (with_r) store_scalar(out, cloud.ring[i], big);
  }
  return out;
}

}  // namespace hdmnet::io::detail
