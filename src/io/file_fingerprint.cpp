#include "hdmnet/io/file_fingerprint.h"

#include <cerrno>
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <vector>

#include "hdmnet/core/error.h"

namespace hdmnet::io {

std::string file_fingerprint(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FileError(path, std::string("cannot open: ") + std::strerror(errno));
  uint64_t hash = 0xcbf29ce484222325ull;  // FNV-1a offset basis and prime (64 bit)
  uint64_t size = 0;
  std::vector<char> buffer(1 << 16);
  while (in) {
    in.read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
    const std::streamsize n = in.gcount();
    for (std::streamsize i = 0; i < n; ++i) {
      hash ^= static_cast<unsigned char>(buffer[static_cast<std::size_t>(i)]);
      hash *= 0x100000001b3ull;
    }
    size += static_cast<uint64_t>(n);
  }
  if (in.bad()) throw FileError(path, "read error");
  char text[64];
  std::snprintf(text, sizeof text, "fnv1a64:%016" PRIx64 ":%" PRIu64, hash, size);
  return text;
}

}  // namespace hdmnet::io
