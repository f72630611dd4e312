// Every input the fuzzers ever found (tests/fixtures/fuzz_regressions/<target>/) read again by its reader in the
// normal build: the reader returns or throws hdmnet::Error, nothing else (the fuzz targets' contract, fuzz/).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <map>

#include "hdmnet/core/error.h"
#include "hdmnet/io/io.h"
#include "hdmnet/io/kitti.h"
#include "hdmnet/io/transform_io.h"
#include "test_util.h"

namespace fs = std::filesystem;
using namespace hdmnet;

TEST(FuzzRegressions, EveryFoundInputIsReadOrRefusedWithAnError) {
  const fs::path root = fs::path(HDMNET_TEST_FIXTURES_DIR) / "fuzz_regressions";
  ASSERT_TRUE(fs::is_directory(root)) << root;
  // The extension each target gives its input, and its reader.
  const std::map<std::string, std::pair<std::string, std::function<void(const std::string&)>>> readers = {
      {"kitti_bin", {".bin", [](const std::string& p) { (void)io::read_point_cloud(p); }}},
      {"nuscenes_bin", {".pcd.bin", [](const std::string& p) { (void)io::read_point_cloud(p); }}},
      {"pcd", {".pcd", [](const std::string& p) { (void)io::read_point_cloud(p); }}},
      {"ply", {".ply", [](const std::string& p) { (void)io::read_point_cloud(p); }}},
      {"pair_list", {".txt", [](const std::string& p) { (void)io::read_pair_list(p); }}},
      {"poses", {".txt", [](const std::string& p) { (void)io::read_kitti_poses(p); }}},
      {"calib", {".txt", [](const std::string& p) { (void)io::read_kitti_calib(p); }}},
      {"transform", {".txt", [](const std::string& p) { (void)io::read_transform_file(p); }}},
  };
  test::TempDir dir;
  std::size_t inputs = 0;
  for (const auto& [target, reader] : readers) {
    const fs::path folder = root / target;
    if (!fs::is_directory(folder)) continue;
    for (const auto& entry : fs::directory_iterator(folder)) {
      const std::string copy = dir.file("input" + reader.first);
      fs::copy_file(entry.path(), copy, fs::copy_options::overwrite_existing);
      ++inputs;
      try {
        reader.second(copy);
      } catch (const Error&) {
        // refused clearly: the contract
      } catch (const std::exception& e) {
        ADD_FAILURE() << target << "/" << entry.path().filename() << ": not an hdmnet::Error: " << e.what();
      }
    }
  }
  RecordProperty("inputs", static_cast<int>(inputs));
  // The fuzzers' seeds (fuzz/seeds/<target>/) are valid files of each format: read without an error.
  const fs::path seeds = fs::path(HDMNET_TEST_FIXTURES_DIR) / ".." / ".." / "fuzz" / "seeds";
  std::size_t read = 0;
  for (const auto& [target, reader] : readers) {
    if (!fs::is_directory(seeds / target)) continue;
    for (const auto& entry : fs::directory_iterator(seeds / target)) {
      const std::string copy = dir.file("seed" + reader.first);
      fs::copy_file(entry.path(), copy, fs::copy_options::overwrite_existing);
      EXPECT_NO_THROW(reader.second(copy)) << target << "/" << entry.path().filename();
      ++read;
    }
  }
  EXPECT_GE(read, 12u) << "the seeds of every target";
}
