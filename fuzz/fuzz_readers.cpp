// libFuzzer targets for every reader (issue 12 item 5): one source, one executable per reader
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
#include "hdmnet/core/io.h"
#include "hdmnet/core/kitti.h"
#include "hdmnet/core/transform_io.h"
#if HDMNET_FUZZ_CHECKPOINT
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

void read_it(const std::string& path) {
  using namespace hdmnet;
#if HDMNET_FUZZ_POINT_CLOUD
  // Both policies for non-finite points: the error path and the dropping path.
  ReadOptions keep;
  try {
    (void)read_point_cloud(path, keep);
  } catch (const Error&) {
  }
  ReadOptions drop;
  drop.non_finite = NonFinitePolicy::kDrop;
  (void)read_point_cloud(path, drop);
#elif HDMNET_FUZZ_PAIR_LIST
  (void)read_pair_list(path);
#elif HDMNET_FUZZ_POSES
  (void)read_kitti_poses(path);
#elif HDMNET_FUZZ_CALIB
  (void)read_kitti_calib(path);
#elif HDMNET_FUZZ_TRANSFORM
  (void)read_transform_file(path);
#elif HDMNET_FUZZ_CHECKPOINT
  (void)model::read_checkpoint_info(path);
  (void)model::load_checkpoint(path, torch::kCPU);
#else
#error "HDMNET_FUZZ_TARGET selects no reader"
#endif
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
#if HDMNET_FUZZ_CHECKPOINT
  // A seed the fuzzer cannot find by itself (a valid torch archive): a tiny checkpoint, written when asked.
  if (const char* dir = std::getenv("HDMNET_FUZZ_SEED_DIR")) {
    hdmnet::model::HDMNetOptions o;
    o.num_points = 64;
    o.layers[0] = {32, 8, {8, 8, 8}, {8, 8}};
    o.layers[1] = {16, 8, {8, 8, 8}, {8, 8}};
    o.layers[2] = {8, 4, {8, 8, 8}, {8, 8}};
    o.coarse_width = 8;
    o.mask_hidden = 4;
    hdmnet::model::HDMNet net(o);
    hdmnet::model::save_checkpoint(std::string(dir) + "/tiny.pt", net, {{"trained", false}});
  }
#endif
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
