// libFuzzer targets for every reader: one source, one executable per reader
// (HDMNET_FUZZ_TARGET). Each input is written to a file with the reader's extension and read back. The contract:
// the reader returns, or throws hdmnet::Error (a FileError naming the file); anything else (a crash, an ASan or
// UBSan report, another exception, a hang, a leak) is a finding. Built by -DHDMNET_BUILD_FUZZERS=ON with clang
// (fuzz/CMakeLists.txt); run by scripts/run_fuzzers.sh.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "hdmnet/core/error.h"
#include "hdmnet/io/io.h"
#include "hdmnet/io/kitti.h"
#include "hdmnet/io/transform_io.h"
#if HDMNET_FUZZ_CHECKPOINT || HDMNET_FUZZ_CHECKPOINT_PICKLE
#include <zip.h>

#include <filesystem>
#include <vector>

#include "hdmnet/model/checkpoint.h"
#endif

namespace {

#define HDMNET_STR2(x) #x
#define HDMNET_STR(x) HDMNET_STR2(x)

// One file per process (libFuzzer may run several jobs side by side), in the RAM-backed /dev/shm when it exists.
const std::string& scratch_path() {
  static const std::string path = [] {
    const char* dir = access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp";
    return std::string(dir) + "/hdmnet-fuzz-" + std::to_string(getpid()) + HDMNET_STR(HDMNET_FUZZ_SUFFIX);
  }();
  return path;
}

#if HDMNET_FUZZ_CHECKPOINT || HDMNET_FUZZ_CHECKPOINT_PICKLE
// A tiny checkpoint (a valid torch archive, which the fuzzer cannot find by itself).
void save_tiny_checkpoint(const std::string& path) {
  hdmnet::model::HDMNetOptions o;
  o.num_points = 64;
  o.layers[0] = {32, 8, {8, 8, 8}, {8, 8}};
  o.layers[1] = {16, 8, {8, 8, 8}, {8, 8}};
  o.layers[2] = {8, 4, {8, 8, 8}, {8, 8}};
  o.coarse_width = 8;
  o.mask_hidden = 4;
  hdmnet::model::HDMNet net(o);
  hdmnet::model::save_checkpoint(path, net, {{"trained", false}});
}
#endif

#if HDMNET_FUZZ_CHECKPOINT_PICKLE
const std::string& template_checkpoint() {
  static const std::string path = [] {
    const std::string p = scratch_path() + ".template.pt";
    save_tiny_checkpoint(p);
    return p;
  }();
  return path;
}

// checkpoint_pickle: the input is the archive's data.pkl, put into the tiny checkpoint by libzip so that the archive
// and its CRCs are right: this reaches the pickle check and LibTorch's unpickler, which checkpoint's random byte
// changes mostly cannot (libzip refuses them on their CRC).
void with_pickle(const std::string& pickle_path, const std::string& archive_path) {
  std::ifstream in(pickle_path, std::ios::binary);
  const std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::filesystem::copy_file(template_checkpoint(), archive_path, std::filesystem::copy_options::overwrite_existing);
  int code = 0;
  zip_t* z = zip_open(archive_path.c_str(), 0, &code);
  if (!z) std::abort();
  const zip_int64_t index = zip_name_locate(z, "archive/data.pkl", 0);
  zip_source_t* src = zip_source_buffer(z, bytes.data(), bytes.size(), 0);
  if (index < 0 || !src || zip_file_replace(z, static_cast<zip_uint64_t>(index), src, 0) != 0 ||
      zip_set_file_compression(z, static_cast<zip_uint64_t>(index), ZIP_CM_STORE, 0) != 0 || zip_close(z) != 0)
    std::abort();
}
#endif

void read_it(const std::string& path) {
  using namespace hdmnet;
#if HDMNET_FUZZ_POINT_CLOUD
  // Both policies for non-finite points: the error path and the dropping path.
  io::ReadOptions keep;
  try {
    (void)io::read_point_cloud(path, keep);
  } catch (const Error&) {
  }
  io::ReadOptions drop;
  drop.non_finite = io::NonFinitePolicy::kDrop;
  (void)io::read_point_cloud(path, drop);
#elif HDMNET_FUZZ_PAIR_LIST
  (void)io::read_pair_list(path);
#elif HDMNET_FUZZ_POSES
  (void)io::read_kitti_poses(path);
#elif HDMNET_FUZZ_CALIB
  (void)io::read_kitti_calib(path);
#elif HDMNET_FUZZ_TRANSFORM
  (void)io::read_transform_file(path);
#elif HDMNET_FUZZ_CHECKPOINT
  (void)model::read_checkpoint_info(path);
  (void)model::load_checkpoint(path, torch::kCPU);
#elif HDMNET_FUZZ_CHECKPOINT_PICKLE
  const std::string archive = path + ".pt";
  with_pickle(path, archive);
  (void)model::read_checkpoint_info(archive);
  (void)model::load_checkpoint(archive, torch::kCPU);
#else
#error "HDMNET_FUZZ_TARGET selects no reader"
#endif
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  // The seed the fuzzer cannot find by itself, written when asked: a tiny checkpoint, or its data.pkl.
  if (const char* dir = std::getenv("HDMNET_FUZZ_SEED_DIR")) {
#if HDMNET_FUZZ_CHECKPOINT
    save_tiny_checkpoint(std::string(dir) + "/tiny.pt");
#elif HDMNET_FUZZ_CHECKPOINT_PICKLE
    int code = 0;
    zip_t* z = zip_open(template_checkpoint().c_str(), ZIP_RDONLY, &code);
    zip_stat_t st;
    zip_file_t* f = z && zip_stat(z, "archive/data.pkl", 0, &st) == 0 ? zip_fopen(z, "archive/data.pkl", 0) : nullptr;
    if (!f) std::abort();
    std::vector<char> bytes(st.size);
    if (zip_fread(f, bytes.data(), st.size) != static_cast<zip_int64_t>(st.size)) std::abort();
    zip_fclose(f);
    zip_discard(z);
    std::ofstream(std::string(dir) + "/tiny_data.pkl", std::ios::binary).write(bytes.data(), bytes.size());
#else
    (void)dir;
#endif
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string& path = scratch_path();
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  try {
    read_it(path);
  } catch (const hdmnet::Error&) {
    // The contract: bad input is a clear error.
  }
  return 0;
}
