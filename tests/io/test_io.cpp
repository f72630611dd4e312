// Point-cloud I/O: readers against files written byte by byte here, round trips of every format and encoding,
// and the error messages of every bad input.
#include <lzf.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "hdmnet/core/error.h"
#include "hdmnet/io/file_fingerprint.h"
#include "hdmnet/io/io.h"
#include "test_util.h"

namespace hdmnet {
namespace {

using test::append_be;
using test::append_le;
using test::read_bytes;
using test::TempDir;
using test::write_bytes;

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

// The FileError `f` throws (a failure when it throws nothing or something else).
template <typename F>
FileError file_error_of(F&& f) {
  try {
    f();
  } catch (const FileError& e) {
    return e;
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected a FileError, got: " << e.what();
    return FileError("", "");
  }
  ADD_FAILURE() << "expected a FileError, nothing was thrown";
  return FileError("", "");
}

#define EXPECT_CONTAINS(text, part) \
  EXPECT_NE(std::string(text).find(part), std::string::npos) << "message: " << (text) << "\nshould contain: " << (part)

// Reads and expects a FileError naming `path` and containing every one of `parts`.
FileError expect_read_error(const std::string& path, const std::vector<std::string>& parts,
                            const io::ReadOptions& options = {}) {
  FileError e = file_error_of([&] { io::read_point_cloud(path, options); });
  EXPECT_EQ(e.path(), path);
  EXPECT_CONTAINS(e.what(), path);
  for (const auto& part : parts) EXPECT_CONTAINS(e.what(), part);
  return e;
}

PointCloud make_cloud(std::size_t n, bool with_intensity, bool with_ring, unsigned seed = 1) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> coord(-80.0f, 80.0f);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  PointCloud c;
  // Values whose text or binary form is easy to get wrong come first.
  const std::vector<Eigen::Vector3f> special = {
      {0.1f, -0.0f, 1e-30f},
      {std::numeric_limits<float>::max(), std::numeric_limits<float>::lowest(), 1e-40f /* subnormal */},
      {-123456.789f, 3.4028e38f, 16777217.0f},
  };
  for (std::size_t i = 0; i < n; ++i) {
    c.xyz.push_back(i < special.size() ? special[i] : Eigen::Vector3f(coord(rng), coord(rng), coord(rng)));
    if (with_intensity) c.intensity.push_back(i == 0 ? 0.3f : unit(rng));
    if (with_ring) c.ring.push_back(static_cast<uint16_t>(i == 1 ? 65535 : i % 64));
  }
  return c;
}

// Bit-exact comparison (so -0.0f and subnormals count).
void expect_same(const PointCloud& a, const PointCloud& b) {
  ASSERT_EQ(a.size(), b.size());
  ASSERT_EQ(a.intensity.size(), b.intensity.size());
  ASSERT_EQ(a.ring.size(), b.ring.size());
  for (std::size_t i = 0; i < a.size(); ++i)
    for (int k = 0; k < 3; ++k)
      ASSERT_EQ(std::memcmp(&a.xyz[i][k], &b.xyz[i][k], sizeof(float)), 0)
          << "point " << i << " axis " << k << ": " << a.xyz[i][k] << " vs " << b.xyz[i][k];
  for (std::size_t i = 0; i < a.intensity.size(); ++i)
    ASSERT_EQ(std::memcmp(&a.intensity[i], &b.intensity[i], sizeof(float)), 0) << "intensity " << i;
  EXPECT_EQ(a.ring, b.ring);
}

void expect_point(const PointCloud& c, std::size_t i, float x, float y, float z) {
  ASSERT_LT(i, c.size());
  EXPECT_EQ(c.xyz[i].x(), x) << "point " << i;
  EXPECT_EQ(c.xyz[i].y(), y) << "point " << i;
  EXPECT_EQ(c.xyz[i].z(), z) << "point " << i;
}

std::string kitti_bytes(const std::vector<std::array<float, 4>>& points) {
  std::string b;
  for (const auto& p : points)
    for (float v : p) append_le(b, v);
  return b;
}

// ---------------------------------------------------------------- formats and names

TEST(CloudFormat, FromPathByExtensionCaseInsensitive) {
  EXPECT_EQ(io::format_from_path("a/b/000001.bin"), io::CloudFormat::kKittiBin);
  EXPECT_EQ(io::format_from_path("n015-2018__LIDAR_TOP__1.pcd.bin"), io::CloudFormat::kNuscenesBin);
  EXPECT_EQ(io::format_from_path("X.PCD.BIN"), io::CloudFormat::kNuscenesBin);
  EXPECT_EQ(io::format_from_path("scan.Bin"), io::CloudFormat::kKittiBin);
  EXPECT_EQ(io::format_from_path("scan.pcd"), io::CloudFormat::kPcd);
  EXPECT_EQ(io::format_from_path("scan.PLY"), io::CloudFormat::kPly);
  EXPECT_EQ(io::format_from_path("dir.pcd/scan.ply"), io::CloudFormat::kPly);
}

TEST(CloudFormat, UnknownExtensionNamesPathAndKnownOnes) {
  for (const std::string path : {"scan.xyz", "scan", "scan.bin.gz"}) {
    try {
      io::format_from_path(path);
      ADD_FAILURE() << "no error for " << path;
    } catch (const Error& e) {
      EXPECT_CONTAINS(e.what(), path);
      for (const char* ext : {".bin", ".pcd.bin", ".pcd", ".ply"}) EXPECT_CONTAINS(e.what(), ext);
    }
  }
  TempDir dir;
  const std::string path = dir.file("scan.xyz");
  write_bytes(path, kitti_bytes({{1, 2, 3, 4}}));
  expect_read_error(path, {"unknown point-cloud extension"});
  FileError w = file_error_of([&] { io::write_point_cloud(path + "2", make_cloud(3, false, false)); });
  EXPECT_CONTAINS(w.what(), path + "2");
}

TEST(CloudFormat, ParseAndNames) {
  EXPECT_EQ(io::parse_cloud_format("kitti"), io::CloudFormat::kKittiBin);
  EXPECT_EQ(io::parse_cloud_format("bin"), io::CloudFormat::kKittiBin);
  EXPECT_EQ(io::parse_cloud_format("nuscenes"), io::CloudFormat::kNuscenesBin);
  EXPECT_EQ(io::parse_cloud_format("pcd.bin"), io::CloudFormat::kNuscenesBin);
  EXPECT_EQ(io::parse_cloud_format("pcd"), io::CloudFormat::kPcd);
  EXPECT_EQ(io::parse_cloud_format("ply"), io::CloudFormat::kPly);
  EXPECT_EQ(io::parse_cloud_format("auto"), io::CloudFormat::kAuto);
  for (io::CloudFormat f : {io::CloudFormat::kAuto, io::CloudFormat::kKittiBin, io::CloudFormat::kNuscenesBin,
                            io::CloudFormat::kPcd, io::CloudFormat::kPly})
    EXPECT_EQ(io::parse_cloud_format(io::cloud_format_name(f)), f) << io::cloud_format_name(f);
  try {
    io::parse_cloud_format("las");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_CONTAINS(e.what(), "'las'");
    EXPECT_CONTAINS(e.what(), "kitti");
  }
}

TEST(CloudFormat, ExplicitFormatOverridesExtension) {
  TempDir dir;
  const std::string path = dir.file("scan.dat");
  const PointCloud c = make_cloud(5, true, true);
  io::WriteOptions w;
  w.format = io::CloudFormat::kNuscenesBin;
  io::write_point_cloud(path, c, w);
  EXPECT_EQ(read_bytes(path).size(), 5u * 20u);
  io::ReadOptions r;
  r.format = io::CloudFormat::kNuscenesBin;
  expect_same(io::read_point_cloud(path, r), c);
}

// ---------------------------------------------------------------- KITTI .bin and nuScenes .pcd.bin

TEST(KittiBin, ReadsHandWrittenPoints) {
  TempDir dir;
  const std::string path = dir.file("000000.bin");
  write_bytes(path, kitti_bytes({{1.5f, -2.25f, 3.0f, 0.5f}, {10.0f, 20.0f, -30.0f, 0.0f}, {0.1f, 0.2f, 0.3f, 1.0f}}));
  const PointCloud c = io::read_point_cloud(path);
  ASSERT_EQ(c.size(), 3u);
  expect_point(c, 0, 1.5f, -2.25f, 3.0f);
  expect_point(c, 1, 10.0f, 20.0f, -30.0f);
  expect_point(c, 2, 0.1f, 0.2f, 0.3f);
  EXPECT_EQ(c.intensity, (std::vector<float>{0.5f, 0.0f, 1.0f}));
  EXPECT_FALSE(c.has_ring());
}

TEST(NuscenesBin, ReadsHandWrittenPoints) {
  TempDir dir;
  const std::string path = dir.file("n008__LIDAR_TOP__1533151603547590.pcd.bin");
  std::string b;
  for (float v : {1.0f, 2.0f, 3.0f, 12.0f, 0.0f, -4.5f, 5.5f, -0.25f, 255.0f, 31.0f}) append_le(b, v);
  write_bytes(path, b);
  const PointCloud c = io::read_point_cloud(path);
  ASSERT_EQ(c.size(), 2u);
  expect_point(c, 0, 1.0f, 2.0f, 3.0f);
  expect_point(c, 1, -4.5f, 5.5f, -0.25f);
  EXPECT_EQ(c.intensity, (std::vector<float>{12.0f, 255.0f}));
  EXPECT_EQ(c.ring, (std::vector<uint16_t>{0, 31}));
}

TEST(NuscenesBin, RingOutOfRangeIsAnError) {
  TempDir dir;
  const std::string path = dir.file("bad.pcd.bin");
  std::string b;
  for (float v : {1.0f, 2.0f, 3.0f, 12.0f, 1.0f, 1.0f, 2.0f, 3.0f, 12.0f, -1.0f}) append_le(b, v);
  write_bytes(path, b);
  expect_read_error(path, {"point 1", "ring -1", "0..65535"});
}

TEST(KittiBin, SizeNotAMultipleOf16) {
  TempDir dir;
  const std::string path = dir.file("000001.bin");
  std::string b = kitti_bytes({{1, 2, 3, 4}, {5, 6, 7, 8}, {9, 10, 11, 12}});
  b.resize(b.size() - 5);  // a scan cut off mid-record
  write_bytes(path, b);
  expect_read_error(path, {"size 43 bytes", "multiple of 16", "KITTI", "truncated"});
}

TEST(NuscenesBin, SizeNotAMultipleOf20) {
  TempDir dir;
  const std::string path = dir.file("x.pcd.bin");
  write_bytes(path, kitti_bytes({{1, 2, 3, 4}, {5, 6, 7, 8}}));  // 32 bytes: a KITTI file under a nuScenes name
  expect_read_error(path, {"size 32 bytes", "multiple of 20", "nuScenes"});
}

TEST(KittiBin, ZeroByteFileIsEmpty) {
  TempDir dir;
  const std::string path = dir.file("empty.bin");
  write_bytes(path, "");
  expect_read_error(path, {"contains no points"});
  io::ReadOptions options;
  options.allow_empty = true;
  EXPECT_TRUE(io::read_point_cloud(path, options).empty());
}

TEST(ReadPointCloud, MissingFile) {
  TempDir dir;
  const std::string path = dir.file("nope/000000.bin");
  expect_read_error(path, {"no such file"});
}

TEST(ReadPointCloud, UnopenablePathSaysWhy) {
  TempDir dir;
  write_bytes(dir.file("scan.bin"), kitti_bytes({{1, 2, 3, 4}}));
  const std::string path = dir.file("scan.bin/000000.bin");  // a file used as a folder
  expect_read_error(path, {"cannot open", "Not a directory"});
}

TEST(ReadPointCloud, DirectoryIsNotAFile) {
  TempDir dir;
  const std::string path = dir.file("folder.bin");
  std::filesystem::create_directory(path);
  expect_read_error(path, {"directory"});
}

// ---------------------------------------------------------------- non-finite coordinates, every policy

class NonFinite : public ::testing::TestWithParam<std::string> {};

// The same four points in every format: two are finite.
std::string write_with_non_finite(const TempDir& dir, const std::string& ext) {
  const std::string path = dir.file("nonfinite." + ext);
  if (ext == "bin") {
    write_bytes(path, kitti_bytes({{1, 2, 3, 0.1f}, {kNaN, 0, 0, 0.2f}, {4, 5, 6, 0.3f}, {0, -kInf, 0, 0.4f}}));
  } else if (ext == "pcd") {
    write_bytes(path,
                "VERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\nWIDTH 4\nHEIGHT 1\nPOINTS 4\n"
                "DATA ascii\n1 2 3 0.1\nnan 0 0 0.2\n4 5 6 0.3\n0 -inf 0 0.4\n");
  } else {
    write_bytes(path,
                "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
                "property float intensity\nend_header\n1 2 3 0.1\nnan 0 0 0.2\n4 5 6 0.3\n0 -inf 0 0.4\n");
  }
  return path;
}

TEST_P(NonFinite, ErrorNamesFirstPointAndCount) {
  TempDir dir;
  const std::string path = write_with_non_finite(dir, GetParam());
  expect_read_error(path, {"2 of 4 points", "non-finite", "point 1 ", "nan"});
}

TEST_P(NonFinite, DropKeepsAttributesAligned) {
  TempDir dir;
  const std::string path = write_with_non_finite(dir, GetParam());
  io::ReadOptions options;
  options.non_finite = io::NonFinitePolicy::kDrop;
  const PointCloud c = io::read_point_cloud(path, options);
  ASSERT_EQ(c.size(), 2u);
  expect_point(c, 0, 1, 2, 3);
  expect_point(c, 1, 4, 5, 6);
  EXPECT_EQ(c.intensity, (std::vector<float>{0.1f, 0.3f}));
}

TEST_P(NonFinite, KeepKeepsThem) {
  TempDir dir;
  const std::string path = write_with_non_finite(dir, GetParam());
  io::ReadOptions options;
  options.non_finite = io::NonFinitePolicy::kKeep;
  const PointCloud c = io::read_point_cloud(path, options);
  ASSERT_EQ(c.size(), 4u);
  EXPECT_TRUE(std::isnan(c.xyz[1].x()));
  EXPECT_TRUE(std::isinf(c.xyz[3].y()) && c.xyz[3].y() < 0);
  EXPECT_EQ(c.intensity.size(), 4u);
}

INSTANTIATE_TEST_SUITE_P(AllFormats, NonFinite, ::testing::Values("bin", "pcd", "ply"));

TEST(NonFiniteAll, DroppingEverythingLeavesAnEmptyCloud) {
  TempDir dir;
  const std::string path = dir.file("allnan.bin");
  write_bytes(path, kitti_bytes({{kNaN, 0, 0, 0}, {0, kInf, 0, 0}}));
  io::ReadOptions options;
  options.non_finite = io::NonFinitePolicy::kDrop;
  expect_read_error(path, {"contains no points", "2 non-finite"}, options);
  options.allow_empty = true;
  EXPECT_TRUE(io::read_point_cloud(path, options).empty());
}

// ---------------------------------------------------------------- PCD, written by hand

TEST(Pcd, AsciiWithCommentsNoCountExtraFieldAndShuffledOrder) {
  TempDir dir;
  const std::string text =
      "# .PCD v0.7 - Point Cloud Data file format\n"
      "VERSION 0.7\n"
      "FIELDS rgb z x intensity y\n"
      "SIZE 4 4 4 4 4\n"
      "TYPE F F F F F\n"
      "# no COUNT line: every field has one value\n"
      "WIDTH 2\n"
      "HEIGHT 1\n"
      "VIEWPOINT 0 0 0 1 0 0 0\n"
      "POINTS 2\n"
      "DATA ascii\n"
      "4.2108e+06 3 1 0.5 2\n"
      "\n"
      "4.2108e+06 -6 -4 0.25 -5.5\n";
  for (bool crlf : {false, true}) {
    std::string bytes = text;
    if (crlf)
      for (std::size_t i = 0; (i = bytes.find('\n', i)) != std::string::npos; i += 2) bytes.replace(i, 1, "\r\n");
    const std::string path = dir.file(crlf ? "crlf.pcd" : "lf.pcd");
    write_bytes(path, bytes);
    const PointCloud c = io::read_point_cloud(path);
    ASSERT_EQ(c.size(), 2u) << (crlf ? "CRLF" : "LF");
    expect_point(c, 0, 1, 2, 3);
    expect_point(c, 1, -4, -5.5f, -6);
    EXPECT_EQ(c.intensity, (std::vector<float>{0.5f, 0.25f}));
    EXPECT_FALSE(c.has_ring());
  }
}

TEST(Pcd, BinaryMixedTypesAndMultiValueFields) {
  TempDir dir;
  const std::string path = dir.file("mixed.pcd");
  std::string b =
      "VERSION 0.7\n"
      "FIELDS x y z intensity ring timestamp normal\n"
      "SIZE 4 4 4 1 2 8 4\n"
      "TYPE F F F U U F F\n"
      "COUNT 1 1 1 1 1 1 3\n"
      "WIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA binary\n";
  // Packed records of 4+4+4+1+2+8+12 = 35 bytes: the fields are unaligned.
  const struct {
    float x, y, z;
    uint8_t i;
    uint16_t ring;
    double t;
  } pts[2] = {{1.25f, -2.5f, 3.75f, 200, 63, 1.5e9}, {-7.0f, 8.5f, 0.125f, 7, 1000, -1.0}};
  for (const auto& p : pts) {
    append_le(b, p.x);
    append_le(b, p.y);
    append_le(b, p.z);
    append_le(b, p.i);
    append_le(b, p.ring);
    append_le(b, p.t);
    for (float n : {0.0f, 0.0f, 1.0f}) append_le(b, n);
  }
  write_bytes(path, b);
  const PointCloud c = io::read_point_cloud(path);
  ASSERT_EQ(c.size(), 2u);
  expect_point(c, 0, 1.25f, -2.5f, 3.75f);
  expect_point(c, 1, -7.0f, 8.5f, 0.125f);
  EXPECT_EQ(c.intensity, (std::vector<float>{200.0f, 7.0f}));
  EXPECT_EQ(c.ring, (std::vector<uint16_t>{63, 1000}));
}

TEST(Pcd, BinaryDoubleCoordinatesAndAttributeAliases) {
  TempDir dir;
  const std::string path = dir.file("doubles.pcd");
  std::string b =
      "VERSION .7\nFIELDS _ reflectance x y z laser_id\nSIZE 1 2 8 8 8 1\nTYPE U I F F F U\nCOUNT 3 1 1 1 1 1\n"
      "WIDTH 1\nHEIGHT 2\nPOINTS 2\nDATA binary\n";
  for (int k = 0; k < 3; ++k) append_le<uint8_t>(b, 0xAB);  // padding field
  append_le<int16_t>(b, -300);
  append_le(b, 0.1);
  append_le(b, -1e5);
  append_le(b, 123.456);
  append_le<uint8_t>(b, 5);
  for (int k = 0; k < 3; ++k) append_le<uint8_t>(b, 0);
  append_le<int16_t>(b, 42);
  append_le(b, 2.0);
  append_le(b, 4.0);
  append_le(b, 8.0);
  append_le<uint8_t>(b, 255);
  write_bytes(path, b);
  const PointCloud c = io::read_point_cloud(path);
  ASSERT_EQ(c.size(), 2u);
  expect_point(c, 0, static_cast<float>(0.1), -1e5f, static_cast<float>(123.456));
  expect_point(c, 1, 2, 4, 8);
  EXPECT_EQ(c.intensity, (std::vector<float>{-300.0f, 42.0f}));
  EXPECT_EQ(c.ring, (std::vector<uint16_t>{5, 255}));
}

// Fields "label x y z ring" (U1 F4 F4 F4 U2): column-major, so x's column starts after all the labels.
std::string compressed_pcd(bool corrupt_size) {
  const float xs[3] = {1, 2, 3}, ys[3] = {-1, -2, -3}, zs[3] = {0.5f, 0.25f, 0.125f};
  const uint16_t rings[3] = {9, 8, 7};
  std::string raw;
  for (uint8_t label : {1, 2, 3}) append_le(raw, label);
  for (float v : xs) append_le(raw, v);
  for (float v : ys) append_le(raw, v);
  for (float v : zs) append_le(raw, v);
  for (uint16_t v : rings) append_le(raw, v);
  std::string packed(raw.size() * 2 + 64, '\0');
  const unsigned n =
      lzf_compress(raw.data(), static_cast<unsigned>(raw.size()), packed.data(), static_cast<unsigned>(packed.size()));
  EXPECT_GT(n, 0u);
  std::string b =
      "VERSION 0.7\nFIELDS label x y z ring\nSIZE 1 4 4 4 2\nTYPE U F F F U\nCOUNT 1 1 1 1 1\nWIDTH 3\nHEIGHT 1\n"
      "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\nDATA binary_compressed\n";
  append_le<uint32_t>(b, n);
  append_le<uint32_t>(b, static_cast<uint32_t>(raw.size()) + (corrupt_size ? 1 : 0));
  b.append(packed.data(), n);
  return b;
}

TEST(Pcd, BinaryCompressedByHand) {
  TempDir dir;
  const std::string path = dir.file("compressed.pcd");
  write_bytes(path, compressed_pcd(false));
  const PointCloud c = io::read_point_cloud(path);
  ASSERT_EQ(c.size(), 3u);
  expect_point(c, 0, 1, -1, 0.5f);
  expect_point(c, 1, 2, -2, 0.25f);
  expect_point(c, 2, 3, -3, 0.125f);
  EXPECT_FALSE(c.has_intensity());
  EXPECT_EQ(c.ring, (std::vector<uint16_t>{9, 8, 7}));
}

TEST(Pcd, OldVersionWithoutSizeAndType) {
  TempDir dir;
  const std::string path = dir.file("old.pcd");
  write_bytes(path, "VERSION .5\nFIELDS x y z\nPOINTS 1\nDATA ascii\n1 2 3\n");
  const PointCloud c = io::read_point_cloud(path);
  ASSERT_EQ(c.size(), 1u);
  expect_point(c, 0, 1, 2, 3);
  write_bytes(path, "VERSION 0.7\nFIELDS x y z\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n");
  EXPECT_EQ(expect_read_error(path, {"no SIZE line"}).line(), 5);
}

// ---------------------------------------------------------------- PCD, bad input

struct BadPcd {
  const char* name;
  std::string bytes;
  std::vector<std::string> parts;
  int line;  // the line the message must name; 0: none
};

class PcdErrors : public ::testing::TestWithParam<BadPcd> {};

TEST_P(PcdErrors, NamePathLineAndProblem) {
  TempDir dir;
  const std::string path = dir.file(std::string(GetParam().name) + ".pcd");
  write_bytes(path, GetParam().bytes);
  const FileError e = expect_read_error(path, GetParam().parts);
  EXPECT_EQ(e.line(), GetParam().line) << e.what();
  if (GetParam().line > 0) {
    EXPECT_CONTAINS(e.what(), path + ":" + std::to_string(GetParam().line) + ": ");
  }
}

const std::string kXyzHeader = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n";

std::string xyz_binary(int declared, int written) {
  std::string b = kXyzHeader + "WIDTH " + std::to_string(declared) + "\nHEIGHT 1\nPOINTS " + std::to_string(declared) +
                  "\nDATA binary\n";
  for (int i = 0; i < written * 3; ++i) append_le(b, static_cast<float>(i));
  return b;
}

INSTANTIATE_TEST_SUITE_P(
    Pcd, PcdErrors,
    ::testing::Values(
        BadPcd{"points_mismatch",
               kXyzHeader + "WIDTH 2\nHEIGHT 1\nPOINTS 3\nDATA ascii\n1 2 3\n4 5 6\n",
               {"POINTS 3 does not match WIDTH * HEIGHT = 2 * 1 = 2"},
               8},
        BadPcd{"short_binary",
               xyz_binary(3, 2) + "abcdef",
               {"truncated", "3 points of 12 bytes need 36 bytes", "found 30", "2 whole points"},
               0},
        BadPcd{"short_ascii",
               kXyzHeader + "WIDTH 3\nHEIGHT 1\nPOINTS 3\nDATA ascii\n1 2 3\n4 5 6\n",
               {"truncated: expected 3 points", "ends after 2"},
               0},
        BadPcd{"short_compressed",
               compressed_pcd(false).substr(0, compressed_pcd(false).size() - 3),
               {"truncated", "compressed data declares"},
               0},
        BadPcd{"bad_uncompressed_size", compressed_pcd(true), {"uncompressed size 46 bytes", "3 points of 15"}, 0},
        BadPcd{"no_x",
               "VERSION 0.7\nFIELDS y z intensity\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n",
               {"no 'x' field", "FIELDS: y z intensity"},
               2},
        BadPcd{"type_count",
               "VERSION 0.7\nFIELDS x y z i\nSIZE 4 4 4 4\nTYPE F F F\nWIDTH 1\nDATA ascii\n1 2 3 4\n",
               {"TYPE has 3 entries but FIELDS has 4"},
               4},
        BadPcd{"size_count",
               "VERSION 0.7\nFIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 1\nDATA ascii\n1 2 3\n",
               {"SIZE has 2 entries but FIELDS has 3"},
               3},
        BadPcd{"bad_size",
               "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 3\nTYPE F F F\nWIDTH 1\nDATA ascii\n1 2 3\n",
               {"SIZE entry 3 is 3"},
               3},
        BadPcd{"float_size",
               "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 2\nTYPE F F F\nWIDTH 1\nDATA ascii\n1 2 3\n",
               {"'z' has TYPE F with SIZE 2"},
               4},
        BadPcd{"bad_type",
               "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F D\nWIDTH 1\nDATA ascii\n1 2 3\n",
               {"TYPE entry 3 is 'D'"},
               4},
        BadPcd{"bad_data",
               kXyzHeader + "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA foo\n1 2 3\n",
               {"unknown DATA encoding 'foo'"},
               9},
        BadPcd{"no_data", kXyzHeader + "WIDTH 1\nHEIGHT 1\nPOINTS 1\n", {"without a DATA line"}, 8},
        BadPcd{
            "bad_width", kXyzHeader + "WIDTH many\nDATA ascii\n1 2 3\n", {"WIDTH needs one non-negative integer"}, 6},
        BadPcd{"bad_version",
               "VERSION 0.8\n" + kXyzHeader.substr(12) + "WIDTH 1\nDATA ascii\n1 2 3\n",
               {"unsupported PCD VERSION '0.8'"},
               1},
        BadPcd{"unknown_line",
               kXyzHeader + "COLOR 1\nWIDTH 1\nDATA ascii\n1 2 3\n",
               {"unknown PCD header line", "'COLOR'"},
               6},
        BadPcd{"not_pcd", "ply\nformat ascii 1.0\n", {"not a PCD file?"}, 1},
        BadPcd{"duplicate", kXyzHeader + "WIDTH 1\nWIDTH 1\nDATA ascii\n1 2 3\n", {"duplicate WIDTH", "line 6"}, 7},
        BadPcd{"xyz_count",
               "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 2 1 1\nWIDTH 1\nDATA ascii\n"
               "1 1 2 3\n",
               {"'x' has COUNT 2"},
               5},
        BadPcd{"ascii_nan_word",
               kXyzHeader + "WIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n1 2 3\n4 five 6\n",
               {"value 'five' of field 'y' is not a number"},
               11},
        BadPcd{"ascii_few",
               kXyzHeader + "WIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n1 2 3\n4 5\n",
               {"expected 3 values", "found 2"},
               11},
        BadPcd{"ascii_extra_lines",
               kXyzHeader + "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3\n4 5 6\n",
               {"more data lines than the 1 points"},
               11},
        BadPcd{"zero_bytes", "", {"empty (0 bytes)"}, 0}),
    [](const ::testing::TestParamInfo<BadPcd>& info) { return std::string(info.param.name); });

// ---------------------------------------------------------------- PLY, written by hand

TEST(Ply, AsciiWithFaceListAfterVertices) {
  TempDir dir;
  const std::string path = dir.file("mesh.ply");
  write_bytes(path,
              "ply\n"
              "format ascii 1.0\n"
              "comment written by hand\n"
              "obj_info a test mesh\n"
              "element vertex 3\n"
              "property float x\n"
              "property float y\n"
              "property float z\n"
              "property uchar red\n"
              "property float scalar_Intensity\n"
              "property ushort ring\n"
              "element face 2\n"
              "property list uchar int vertex_indices\n"
              "end_header\n"
              "1 2 3 255 0.5 7\n"
              "-4.5 5e-1 +6 0 1 0\n"
              "7 8 9 12 0.125 65535\n"
              "3 0 1 2\n"
              "4 0 1 2 0\n");
  const PointCloud c = io::read_point_cloud(path);
  ASSERT_EQ(c.size(), 3u);
  expect_point(c, 0, 1, 2, 3);
  expect_point(c, 1, -4.5f, 0.5f, 6);
  expect_point(c, 2, 7, 8, 9);
  EXPECT_EQ(c.intensity, (std::vector<float>{0.5f, 1.0f, 0.125f}));
  EXPECT_EQ(c.ring, (std::vector<uint16_t>{7, 0, 65535}));
}

// Double x y z with a uchar list inside the vertex element, a camera element before it and faces after it.
template <bool kBig>
std::string binary_ply() {
  auto put = [](std::string& s, auto v) {
    if (kBig) {
      append_be(s, v);
    } else {
      append_le(s, v);
    }
  };
  std::string b = std::string("ply\nformat ") + (kBig ? "binary_big_endian" : "binary_little_endian") +
                  " 1.0\n"
                  "comment camera first, so the reader must skip a whole element\n"
                  "element camera 1\n"
                  "property list uchar float params\n"
                  "property int id\n"
                  "element vertex 2\n"
                  "property double x\n"
                  "property list uchar int neighbours\n"
                  "property double y\n"
                  "property double z\n"
                  "property float reflectance\n"
                  "property uint8 laser_id\n"
                  "element face 1\n"
                  "property list uchar int vertex_indices\n"
                  "end_header\n";
  put(b, uint8_t{2});
  put(b, 1.0f);
  put(b, 2.0f);
  put(b, int32_t{77});
  // vertex 0
  put(b, 1.5);
  put(b, uint8_t{2});
  put(b, int32_t{10});
  put(b, int32_t{11});
  put(b, -2.25);
  put(b, 0.1);
  put(b, 0.75f);
  put(b, uint8_t{12});
  // vertex 1
  put(b, 1e-3);
  put(b, uint8_t{0});
  put(b, 1e6);
  put(b, -3.0);
  put(b, 0.0f);
  put(b, uint8_t{63});
  // face
  put(b, uint8_t{3});
  for (int32_t i : {0, 1, 0}) put(b, i);
  return b;
}

template <bool kBig>
void check_binary_ply() {
  TempDir dir;
  const std::string path = dir.file("binary.ply");
  write_bytes(path, binary_ply<kBig>());
  const PointCloud c = io::read_point_cloud(path);
  ASSERT_EQ(c.size(), 2u);
  expect_point(c, 0, 1.5f, -2.25f, static_cast<float>(0.1));
  expect_point(c, 1, static_cast<float>(1e-3), 1e6f, -3.0f);
  EXPECT_EQ(c.intensity, (std::vector<float>{0.75f, 0.0f}));
  EXPECT_EQ(c.ring, (std::vector<uint16_t>{12, 63}));
}

TEST(Ply, BinaryLittleEndianDoublesAndListInVertex) { check_binary_ply<false>(); }
TEST(Ply, BinaryBigEndianDoublesAndListInVertex) { check_binary_ply<true>(); }

// ---------------------------------------------------------------- PLY, bad input

struct BadPly {
  const char* name;
  std::string bytes;
  std::vector<std::string> parts;
  int line;
};

class PlyErrors : public ::testing::TestWithParam<BadPly> {};

TEST_P(PlyErrors, NamePathLineAndProblem) {
  TempDir dir;
  const std::string path = dir.file(std::string(GetParam().name) + ".ply");
  write_bytes(path, GetParam().bytes);
  const FileError e = expect_read_error(path, GetParam().parts);
  EXPECT_EQ(e.line(), GetParam().line) << e.what();
}

const std::string kPlyXyz = "element vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n";

std::string truncated_binary_ply() {
  std::string b = "ply\nformat binary_little_endian 1.0\n" + kPlyXyz;
  for (int i = 0; i < 8; ++i) append_le(b, static_cast<float>(i));  // 2 vertices and 2/3 of the third
  return b;
}

std::string truncated_list_ply() {
  std::string b = binary_ply<false>();
  const std::size_t body = b.find("end_header\n") + 11;
  // The camera takes 1 + 2*4 + 4 = 13 bytes; vertex 0 is cut inside its list (x, count, then 3 of 8 bytes).
  return b.substr(0, body + 13 + 8 + 1 + 3);
}

INSTANTIATE_TEST_SUITE_P(
    Ply, PlyErrors,
    ::testing::Values(
        BadPly{"truncated_binary", truncated_binary_ply(), {"truncated: expected 3 vertices, file ends after 2"}, 0},
        BadPly{"truncated_in_list", truncated_list_ply(), {"truncated: expected 2 vertices, file ends after 0"}, 0},
        BadPly{"truncated_ascii",
               "ply\nformat ascii 1.0\n" + kPlyXyz + "1 2 3\n",
               {"truncated: expected 3 vertices, file ends after 1"},
               0},
        BadPly{"bad_format",
               "ply\nformat binary_middle_endian 1.0\n" + kPlyXyz,
               {"unknown PLY format 'binary_middle_endian'"},
               2},
        BadPly{"bad_version", "ply\nformat ascii 2.0\n" + kPlyXyz, {"format ascii 1.0"}, 2},
        BadPly{"not_ply", "solid cube\nfacet normal 0 0 1\n", {"not 'ply'"}, 1},
        BadPly{"no_format", "ply\n" + kPlyXyz, {"no format line"}, 6},
        BadPly{"no_end", "ply\nformat ascii 1.0\nelement vertex 1\n", {"without an end_header"}, 3},
        BadPly{"bad_type",
               "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty real y\n",
               {"unknown property type 'real'"},
               5},
        BadPly{"float_list_count",
               "ply\nformat ascii 1.0\nelement face 1\nproperty list float int v\n",
               {"not an integer type"},
               4},
        BadPly{"orphan_property", "ply\nformat ascii 1.0\nproperty float x\n", {"before any element"}, 3},
        BadPly{"bad_element", "ply\nformat ascii 1.0\nelement vertex lots\n", {"element <name> <count>"}, 3},
        BadPly{"no_vertex",
               "ply\nformat ascii 1.0\nelement face 0\nproperty list uchar int v\nend_header\n",
               {"no 'vertex' element"},
               5},
        BadPly{"no_z",
               "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n1 2\n",
               {"no 'z' property"},
               3},
        BadPly{"ascii_word",
               "ply\nformat ascii 1.0\n" + kPlyXyz + "1 2 3\n4 x 6\n7 8 9\n",
               {"value 'x' of property 'y' is not a number"},
               9},
        BadPly{"ascii_few", "ply\nformat ascii 1.0\n" + kPlyXyz + "1 2 3\n4 5\n7 8 9\n", {"too few values", "'z'"}, 9},
        BadPly{"ascii_many", "ply\nformat ascii 1.0\n" + kPlyXyz + "1 2 3 4\n", {"4 values on the line"}, 8},
        BadPly{"unknown_keyword", "ply\nformat ascii 1.0\nvertices 3\n", {"unknown PLY header keyword 'vertices'"}, 3},
        BadPly{"zero_bytes", "", {"empty (0 bytes)"}, 0}),
    [](const ::testing::TestParamInfo<BadPly>& info) { return std::string(info.param.name); });

// ---------------------------------------------------------------- round trips, every format and encoding

struct RoundTrip {
  const char* name;
  std::string ext;
  io::WriteOptions options;
};

class RoundTrips : public ::testing::TestWithParam<RoundTrip> {};

TEST_P(RoundTrips, ExactWithAndWithoutAttributes) {
  const RoundTrip& rt = GetParam();
  TempDir dir;
  const bool fixed = rt.ext == "bin" || rt.ext == "pcd.bin";
  for (bool with_i : {false, true})
    for (bool with_r : {false, true}) {
      SCOPED_TRACE(std::string("intensity ") + (with_i ? "yes" : "no") + ", ring " + (with_r ? "yes" : "no"));
      const PointCloud c = make_cloud(2000, with_i, with_r);
      const std::string path = dir.file("rt." + rt.ext);
      io::write_point_cloud(path, c, rt.options);
      const PointCloud back = io::read_point_cloud(path);
      if (!fixed) {
        expect_same(back, c);
        continue;
      }
      // Fixed records always hold intensity (0 when missing); only nuScenes carries the ring (0 when missing).
      PointCloud expected = c;
      if (!with_i) expected.intensity.assign(c.size(), 0.0f);
      if (rt.ext == "pcd.bin" && !with_r) expected.ring.assign(c.size(), 0);
      if (rt.ext == "bin") expected.ring.clear();
      expect_same(back, expected);
    }
}

io::WriteOptions pcd_options(io::PcdEncoding e) {
  io::WriteOptions o;
  o.pcd_encoding = e;
  return o;
}
io::WriteOptions ply_options(io::PlyEncoding e) {
  io::WriteOptions o;
  o.ply_encoding = e;
  return o;
}

INSTANTIATE_TEST_SUITE_P(
    AllFormats, RoundTrips,
    ::testing::Values(RoundTrip{"kitti", "bin", {}}, RoundTrip{"nuscenes", "pcd.bin", {}},
                      RoundTrip{"pcd_ascii", "pcd", pcd_options(io::PcdEncoding::kAscii)},
                      RoundTrip{"pcd_binary", "pcd", pcd_options(io::PcdEncoding::kBinary)},
                      RoundTrip{"pcd_compressed", "pcd", pcd_options(io::PcdEncoding::kBinaryCompressed)},
                      RoundTrip{"ply_ascii", "ply", ply_options(io::PlyEncoding::kAscii)},
                      RoundTrip{"ply_little", "ply", ply_options(io::PlyEncoding::kBinaryLittleEndian)},
                      RoundTrip{"ply_big", "ply", ply_options(io::PlyEncoding::kBinaryBigEndian)}),
    [](const ::testing::TestParamInfo<RoundTrip>& info) { return std::string(info.param.name); });

TEST(RoundTripsEmpty, EveryFormatWritesAndReadsAnEmptyCloud) {
  TempDir dir;
  io::ReadOptions allow;
  allow.allow_empty = true;
  for (const std::string ext : {"bin", "pcd.bin", "pcd", "ply"})
    for (int enc = 0; enc < 3; ++enc) {
      io::WriteOptions o;
      o.pcd_encoding = static_cast<io::PcdEncoding>(enc);
      o.ply_encoding = static_cast<io::PlyEncoding>(enc);
      const std::string path = dir.file("empty." + ext);
      io::write_point_cloud(path, PointCloud{}, o);
      EXPECT_TRUE(io::read_point_cloud(path, allow).empty()) << ext << " " << enc;
      expect_read_error(path, {"contains no points"});
    }
}

TEST(PcdWriter, HeaderIsStandard) {
  TempDir dir;
  const std::string path = dir.file("h.pcd");
  io::write_point_cloud(path, make_cloud(3, true, true), pcd_options(io::PcdEncoding::kBinaryCompressed));
  const std::string text = read_bytes(path);
  EXPECT_CONTAINS(text,
                  "VERSION 0.7\nFIELDS x y z intensity ring\nSIZE 4 4 4 4 2\nTYPE F F F F U\nCOUNT 1 1 1 1 1\n"
                  "WIDTH 3\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\nDATA binary_compressed\n");
}

TEST(PlyWriter, HeaderIsStandard) {
  TempDir dir;
  const std::string path = dir.file("h.ply");
  io::write_point_cloud(path, make_cloud(3, true, true), ply_options(io::PlyEncoding::kBinaryBigEndian));
  const std::string text = read_bytes(path);
  EXPECT_EQ(text.rfind("ply\nformat binary_big_endian 1.0\n", 0), 0u);
  EXPECT_CONTAINS(text,
                  "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                  "property float intensity\nproperty ushort ring\nend_header\n");
  // 3 vertices of 4+4+4+4+2 bytes after the header.
  EXPECT_EQ(text.size() - (text.find("end_header\n") + 11), 3u * 18u);
}

// ---------------------------------------------------------------- atomic writes

std::vector<std::string> files_in(const TempDir& dir) {
  std::vector<std::string> names;
  for (const auto& entry : std::filesystem::directory_iterator(dir.path()))
    names.push_back(entry.path().filename().string());
  return names;
}

TEST(WritePointCloud, MissingDirectoryThrowsAndCreatesNothing) {
  TempDir dir;
  const std::string path = dir.file("no/such/dir/scan.pcd");
  FileError e = file_error_of([&] { io::write_point_cloud(path, make_cloud(10, true, false)); });
  EXPECT_EQ(e.path(), path);
  EXPECT_CONTAINS(e.what(), path);
  EXPECT_CONTAINS(e.what(), "cannot open for writing");
  EXPECT_FALSE(std::filesystem::exists(dir.file("no")));
  EXPECT_TRUE(files_in(dir).empty());
}

TEST(WritePointCloud, FailedWriteLeavesExistingFileUntouched) {
  TempDir dir;
  const std::string path = dir.file("scan.ply");
  io::write_point_cloud(path, make_cloud(50, true, true));
  const std::string before = read_bytes(path);
  PointCloud bad = make_cloud(20, true, false);
  bad.intensity.pop_back();  // 19 intensities for 20 points
  FileError e = file_error_of([&] { io::write_point_cloud(path, bad); });
  EXPECT_CONTAINS(e.what(), path);
  EXPECT_CONTAINS(e.what(), "19 intensities for 20 points");
  EXPECT_EQ(read_bytes(path), before);
  EXPECT_EQ(files_in(dir), std::vector<std::string>{"scan.ply"});  // no temporary file left behind
}

TEST(WritePointCloud, OverwriteReplacesCompletely) {
  TempDir dir;
  for (const std::string ext : {"bin", "pcd", "ply"}) {
    const std::string path = dir.file("scan." + ext);
    io::write_point_cloud(path, make_cloud(5000, true, true, 3));
    const PointCloud small = make_cloud(2, true, true, 4);
    io::write_point_cloud(path, small);
    const PointCloud back = io::read_point_cloud(path);
    ASSERT_EQ(back.size(), 2u) << ext;
    if (ext != "bin") expect_same(back, small);
  }
  EXPECT_EQ(files_in(dir).size(), 3u);
  EXPECT_EQ(read_bytes(dir.file("scan.bin")).size(), 2u * 16u);
}

// ---------------------------------------------------------------- file fingerprints

TEST(FileFingerprint, IsFnv1a64OfTheBytesAndTheSize) {
  TempDir dir;
  // FNV-1a 64 reference values: the offset basis for no bytes; "a" and "foobar" from the published test vectors.
  write_bytes(dir.file("empty"), "");
  write_bytes(dir.file("a"), "a");
  write_bytes(dir.file("foobar"), "foobar");
  EXPECT_EQ(io::file_fingerprint(dir.file("empty")), "fnv1a64:cbf29ce484222325:0");
  EXPECT_EQ(io::file_fingerprint(dir.file("a")), "fnv1a64:af63dc4c8601ec8c:1");
  EXPECT_EQ(io::file_fingerprint(dir.file("foobar")), "fnv1a64:85944171f73967e8:6");
}

TEST(FileFingerprint, ChangesWithOneByteAcrossReadBlocks) {
  TempDir dir;
  std::string bytes(200000, 'x');  // longer than one 64 KiB read
  write_bytes(dir.file("m1"), bytes);
  bytes[150000] = 'y';
  write_bytes(dir.file("m2"), bytes);
  EXPECT_NE(io::file_fingerprint(dir.file("m1")), io::file_fingerprint(dir.file("m2")));
  EXPECT_EQ(io::file_fingerprint(dir.file("m1")), io::file_fingerprint(dir.file("m1")));
}

TEST(FileFingerprint, MissingFileNamesIt) {
  TempDir dir;
  const std::string path = dir.file("absent.pt");
  FileError e = file_error_of([&] { io::file_fingerprint(path); });
  EXPECT_EQ(e.path(), path);
}

// ---------------------------------------------------------------- a real KITTI scan (skipped without ../shared)

TEST(RealKitti, ReadsAScanAndRoundTripsThroughPcdAndPly) {
  HDMNET_REQUIRE_SHARED(shared);
  const std::string scan = shared + "/data/kitti00/sequences/00/velodyne/000000.bin";
  if (!std::filesystem::exists(scan)) GTEST_SKIP() << scan << " is absent";
  const PointCloud c = io::read_point_cloud(scan);
  EXPECT_EQ(c.size() * 16, std::filesystem::file_size(scan));
  EXPECT_GT(c.size(), 100000u);
  EXPECT_EQ(count_non_finite(c), 0u);
  TempDir dir;
  io::write_point_cloud(dir.file("a.pcd"), c, pcd_options(io::PcdEncoding::kBinaryCompressed));
  expect_same(io::read_point_cloud(dir.file("a.pcd")), c);
  io::write_point_cloud(dir.file("a.ply"), c);
  expect_same(io::read_point_cloud(dir.file("a.ply")), c);
}

}  // namespace
}  // namespace hdmnet
