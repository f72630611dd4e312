// Helpers shared by the tests: temporary folders, byte writers, the shared-data location.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "hdmnet/core/error.h"

namespace hdmnet::test {

/// A fresh folder under the system temp dir, removed with its content at scope exit.
class TempDir {
 public:
  TempDir() {
    std::random_device rd;
    path_ = std::filesystem::temp_directory_path() / ("hdmnet-test-" + std::to_string(rd()) + std::to_string(rd()));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

inline void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream f(path, std::ios::binary);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

inline std::string read_bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

/// Appends the raw little-endian bytes of a value (this project targets little-endian hosts).
template <typename T>
void append_le(std::string& bytes, T value) {
  char buf[sizeof(T)];
  std::memcpy(buf, &value, sizeof(T));
  bytes.append(buf, sizeof(T));
}
/// Appends the big-endian bytes of a value.
template <typename T>
void append_be(std::string& bytes, T value) {
  char buf[sizeof(T)];
  std::memcpy(buf, &value, sizeof(T));
  for (std::size_t i = 0; i < sizeof(T); ++i) bytes.push_back(buf[sizeof(T) - 1 - i]);
}

/// The result of running a command line: its exit code and stdout + stderr together.
struct CliRun {
  int exit_code;
  std::string output;
};
/// Runs `program args` through the shell, capturing both streams.
inline CliRun run_command(const std::string& program, const std::string& args) {
  const std::string cmd = program + " " + args + " 2>&1";
  FILE* pipe = popen(cmd.c_str(), "r");
  std::string out;
  char buf[4096];
  std::size_t n;
  while ((n = fread(buf, 1, sizeof buf, pipe)) > 0) out.append(buf, n);
  const int status = pclose(pipe);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}
inline bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

/// The message of the hdmnet::Error that `f` throws, or "" when it throws none.
template <typename F>
std::string error_message(F&& f) {
  try {
    f();
  } catch (const ::hdmnet::Error& e) {
    return e.what();
  }
  return "";
}

/// ../shared (or $HDMNET_SHARED_DIR); empty string when absent.
inline std::string shared_dir() {
  const char* env = std::getenv("HDMNET_SHARED_DIR");
  std::string dir = env ? env : HDMNET_SHARED_DIR;
  return std::filesystem::exists(std::filesystem::path(dir) / "data") ? dir : std::string();
}

#define HDMNET_REQUIRE_SHARED(dir_var)                      \
  const std::string dir_var = ::hdmnet::test::shared_dir(); \
  if (dir_var.empty()) GTEST_SKIP() << "../shared is absent (set HDMNET_SHARED_DIR): skipping real-data test"

}  // namespace hdmnet::test
