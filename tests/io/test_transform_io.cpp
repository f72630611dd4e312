// read_transform_file: the --gt files of `hdmnet visualize` and `hdmnet demo`.
#include <gtest/gtest.h>

#include <cmath>

#include "hdmnet/core/error.h"
#include "hdmnet/io/transform_io.h"
#include "test_util.h"

using namespace hdmnet;
using hdmnet::test::TempDir;
using hdmnet::test::write_bytes;

namespace {
std::string message_for(const std::string& path) {
  return hdmnet::test::error_message([&] { io::read_transform_file(path); });
}
}  // namespace

TEST(TransformFile, FourByFourAndThreeByFourGiveTheSameTransform) {
  TempDir dir;
  // A 90 degree yaw and a translation, written by hand: x -> y, y -> -x.
  write_bytes(dir.file("a.txt"), "# T_target_source\n0 -1 0 1.5\n1 0 0 -2\n0 0 1 0.25\n0 0 0 1\n");
  write_bytes(dir.file("b.txt"), "0 -1 0 1.5 1 0 0 -2 0 0 1 0.25");  // one line, KITTI pair-list order
  for (const char* name : {"a.txt", "b.txt"}) {
    const Transform T = io::read_transform_file(dir.file(name));
    const Eigen::Vector3d p = T * Eigen::Vector3d(1, 0, 0);
    EXPECT_NEAR(p.x(), 1.5, 1e-12) << name;
    EXPECT_NEAR(p.y(), -1.0, 1e-12) << name;
    EXPECT_NEAR(p.z(), 0.25, 1e-12) << name;
  }
}

TEST(TransformFile, BadFilesNameTheFileAndTheProblem) {
  TempDir dir;
  write_bytes(dir.file("short.txt"), "1 0 0 0\n0 1 0 0\n0 0 1\n");
  EXPECT_NE(message_for(dir.file("short.txt")).find("short.txt: a transform needs 16 numbers (4x4) or 12"),
            std::string::npos)
      << message_for(dir.file("short.txt"));
  EXPECT_NE(message_for(dir.file("short.txt")).find("got 11"), std::string::npos);
  write_bytes(dir.file("word.txt"), "1 0 0 0\n0 1 0 zero\n0 0 1 0\n");
  EXPECT_NE(message_for(dir.file("word.txt")).find("word.txt:2: 'zero' is not a number"), std::string::npos)
      << message_for(dir.file("word.txt"));
  write_bytes(dir.file("scaled.txt"), "2 0 0 0 0 2 0 0 0 0 2 0");
  EXPECT_NE(message_for(dir.file("scaled.txt")).find("scaled.txt: transform: the 3x3 block is not a rotation"),
            std::string::npos)
      << message_for(dir.file("scaled.txt"));
  write_bytes(dir.file("lastrow.txt"), "1 0 0 0 0 1 0 0 0 0 1 0 0 0 1 1");
  EXPECT_NE(message_for(dir.file("lastrow.txt")).find("lastrow.txt: transform: the last row must be 0 0 0 1"),
            std::string::npos)
      << message_for(dir.file("lastrow.txt"));
  EXPECT_NE(message_for(dir.file("none.txt")).find("none.txt: no such file"), std::string::npos);
  EXPECT_THROW(io::read_transform_file(dir.file("none.txt")), FileError);
}

TEST(TransformFile, WriteThenReadGivesTheTransformBack) {
  TempDir dir;
  Transform T = Transform::Identity();
  T.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, -0.5, 1).normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(12.25, -3.5, 0.125);
  io::write_transform_file(dir.file("gt.txt"), T, "T_target_source of a.bin -> b.bin");
  const std::string text = hdmnet::test::read_bytes(dir.file("gt.txt"));
  EXPECT_EQ(text.rfind("# T_target_source of a.bin -> b.bin\n", 0), 0u) << text;
  const Transform back = io::read_transform_file(dir.file("gt.txt"));
  EXPECT_LT((back.matrix() - T.matrix()).cwiseAbs().maxCoeff(), 1e-8);
  // A non-finite transform is refused and the existing file is left as it was.
  Transform bad = T;
  bad.translation().x() = std::nan("");
  EXPECT_THROW(io::write_transform_file(dir.file("gt.txt"), bad), Error);
  EXPECT_EQ(hdmnet::test::read_bytes(dir.file("gt.txt")), text);
}
