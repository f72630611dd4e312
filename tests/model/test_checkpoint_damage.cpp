// Damaged checkpoints are refused before LibTorch reads them (src/model/pickle_check.cpp): a saved checkpoint with
// one record rewritten through libzip (so that its CRC and the archive are consistent, and only the content is
// wrong), against hand-built pickles whose faults are known byte by byte.
#include <gtest/gtest.h>
#include <torch/torch.h>
#include <zip.h>

#include <fstream>
#include <string>

#include "hdmnet/core/error.h"
#include "hdmnet/model/checkpoint.h"
#include "model_test_util.h"
#include "test_util.h"

using namespace hdmnet::model;

namespace {

// Replaces record `name` of the zip at `path` with `content`, stored (as LibTorch stores records).
void replace_record(const std::string& path, const std::string& name, const std::string& content) {
  int code = 0;
  zip_t* z = zip_open(path.c_str(), 0, &code);
  ASSERT_NE(z, nullptr) << code;
  const zip_int64_t index = zip_name_locate(z, name.c_str(), 0);
  ASSERT_GE(index, 0) << name;
  zip_source_t* src = zip_source_buffer(z, content.data(), content.size(), 0);
  ASSERT_NE(src, nullptr);
  ASSERT_EQ(zip_file_replace(z, static_cast<zip_uint64_t>(index), src, 0), 0) << zip_strerror(z);
  ASSERT_EQ(zip_set_file_compression(z, static_cast<zip_uint64_t>(index), ZIP_CM_STORE, 0), 0);
  ASSERT_EQ(zip_close(z), 0) << zip_strerror(z);
}

std::string save_tiny_checkpoint(const hdmnet::test::TempDir& dir) {
  torch::manual_seed(1);
  HDMNet net(hdmnet::model::test::tiny_options());
  const std::string path = dir.file("good.pt");
  save_checkpoint(path, net, {{"trained", false}});
  return path;
}

std::string refusal(const std::string& path) {
  try {
    (void)read_checkpoint_info(path);
  } catch (const hdmnet::FileError& e) {
    return e.what();
  }
  return "(read)";
}

}  // namespace

TEST(CheckpointDamage, PicklesWithImpossibleFramingAreRefusedNamingTheRecordAndByte) {
  hdmnet::test::TempDir dir;
  const std::string good = save_tiny_checkpoint(dir);
  // The untouched checkpoint reads: no false alarm on LibTorch's own pickles.
  EXPECT_NO_THROW((void)read_checkpoint_info(good));

  struct Case {
    const char* what;
    std::string pickle;  // the whole data.pkl
    std::string expected;
  };
  using namespace std::string_literals;
  const Case cases[] = {
      // PROTO 2, BINUNICODE of length 0x7fffffff with 3 bytes behind it, STOP.
      {"a string longer than the pickle",
       "\x80\x02X\xff\xff\xff\x7f"
       "abc."s,
       "data.pkl, byte 2: length 2147483647 but 4 bytes left"},
      // PROTO 2, EMPTY_TUPLE, LONG_BINPUT 0x40000000 (LibTorch would grow its memo to 2^30 entries), STOP.
      {"a memo index past the pickle", "\x80\x02)r\x00\x00\x00\x40."s, "data.pkl, byte 3: memo index 1073741824"},
      {"an unknown opcode", "\x80\x02\xff."s, "data.pkl, byte 2: unknown pickle opcode 0xff"},
      {"no STOP", "\x80\x02)"s, "data.pkl, no STOP"},
      {"bytes after STOP", "\x80\x02).)"s, "data.pkl, byte 3: STOP before the end"},
      {"a GLOBAL without its newline",
       "\x80\x02"
       "ctorch\n_utils"s,
       "data.pkl, byte 2: text argument"},
  };
  for (const Case& c : cases) {
    const std::string path = dir.file("damaged.pt");
    std::filesystem::copy_file(good, path, std::filesystem::copy_options::overwrite_existing);
    replace_record(path, "archive/data.pkl", c.pickle);
    const std::string why = refusal(path);
    EXPECT_NE(why.find(path), std::string::npos) << c.what << ": " << why;
    EXPECT_NE(why.find(c.expected), std::string::npos) << c.what << ": " << why;
  }
  // A well-framed pickle that is not a checkpoint passes the check, and LibTorch's reader refuses it.
  const std::string path = dir.file("tuple.pt");
  std::filesystem::copy_file(good, path);
  replace_record(path, "archive/data.pkl", "\x80\x02)."s);
  const std::string why = refusal(path);
  EXPECT_EQ(why.find("data.pkl, "), std::string::npos) << why;
  EXPECT_NE(why.find(path), std::string::npos) << why;
}

TEST(CheckpointDamage, ArchivesThatAreNotWholeAreRefused) {
  hdmnet::test::TempDir dir;
  const std::string good = save_tiny_checkpoint(dir);
  std::string bytes;
  {
    std::ifstream in(good, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  auto write = [&](const std::string& name, const std::string& b) {
    std::ofstream(dir.file(name), std::ios::binary) << b;
    return dir.file(name);
  };
  // Cut in half: no central directory.
  EXPECT_NE(refusal(write("half.pt", bytes.substr(0, bytes.size() / 2))).find("not a torch archive"),
            std::string::npos);
  // One byte of a stored record flipped: its CRC-32 no longer matches (LibTorch's reader does not check it).
  const auto at = bytes.find("format_version");
  ASSERT_NE(at, std::string::npos);
  std::string flipped = bytes;
  flipped[at] ^= 0x20;
  const std::string why = refusal(write("flipped.pt", flipped));
  EXPECT_NE(why.find("checkpoint damaged: archive/data.pkl"), std::string::npos) << why;
  // A version LibTorch does not read.
  const std::string path = dir.file("version.pt");
  std::filesystem::copy_file(good, path);
  replace_record(path, "archive/version", "99\n");
  EXPECT_NE(refusal(path).find("no torch archive version LibTorch reads: '99"), std::string::npos) << refusal(path);
}
