#include "pickle_check.h"

#include <caffe2/serialize/inline_container.h>
#include <caffe2/serialize/versions.h>
#if HDMNET_HAVE_LIBZIP
#include <zip.h>
#endif

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <memory>
#include <sstream>
#include <string_view>
#include <vector>

#include "hdmnet/core/error.h"

namespace hdmnet::model::detail {
namespace {

// How an opcode's argument is framed (pickletools' argument descriptors, grouped by how they are read).
enum class Arg { kNone, kFixed, kLength1, kLength4, kLength8, kLine, kTwoLines, kUnknown };
enum class Memo { kNone, kPut, kGet };

struct OpFraming {
  Arg arg = Arg::kUnknown;
  std::size_t fixed = 0;  // bytes of a kFixed argument
  Memo memo = Memo::kNone;
};

bool one_of(std::uint8_t op, std::string_view ops) { return ops.find(static_cast<char>(op)) != std::string_view::npos; }

OpFraming framing_of(std::uint8_t op) {
  using namespace std::string_view_literals;
  if (one_of(op, "(.012NQRabd}el]ost)u\x81\x85\x86\x87\x88\x89\x8f\x90\x91\x92\x93\x94\x97\x98"sv)) return {Arg::kNone};
  if (op == 'h') return {Arg::kFixed, 1, Memo::kGet};        // BINGET
  if (op == 'j') return {Arg::kFixed, 4, Memo::kGet};        // LONG_BINGET
  if (op == 'q') return {Arg::kFixed, 1, Memo::kPut};        // BINPUT
  if (op == 'r') return {Arg::kFixed, 4, Memo::kPut};        // LONG_BINPUT
  if (op == 'g') return {Arg::kLine, 0, Memo::kGet};         // GET
  if (op == 'p') return {Arg::kLine, 0, Memo::kPut};         // PUT
  if (one_of(op, "K\x80\x82"sv)) return {Arg::kFixed, 1};    // BININT1, PROTO, EXT1
  if (one_of(op, "M\x83"sv)) return {Arg::kFixed, 2};        // BININT2, EXT2
  if (one_of(op, "J\x84"sv)) return {Arg::kFixed, 4};        // BININT, EXT4
  if (one_of(op, "G\x95"sv)) return {Arg::kFixed, 8};        // BINFLOAT, FRAME
  if (one_of(op, "UC\x8c\x8a"sv)) return {Arg::kLength1};    // short strings, bytes, unicode; LONG1
  if (one_of(op, "TBX\x8b"sv)) return {Arg::kLength4};       // strings, bytes, unicode; LONG4
  if (one_of(op, "\x8d\x8e\x96"sv)) return {Arg::kLength8};  // 8-byte-length unicode, bytes, bytearray
  if (one_of(op, "ILFSVP"sv)) return {Arg::kLine};           // protocol 0's text arguments
  if (one_of(op, "ci"sv)) return {Arg::kTwoLines};           // GLOBAL, INST: module and name
  return {};
}

std::uint64_t little_endian(const std::uint8_t* p, std::size_t n) {
  std::uint64_t v = 0;
  for (std::size_t i = 0; i < n; ++i) v |= static_cast<std::uint64_t>(p[i]) << (8 * i);
  return v;
}

std::string at(std::size_t pos, const std::string& what) { return "byte " + std::to_string(pos) + ": " + what; }

}  // namespace

std::string pickle_framing_problem(const std::uint8_t* data, std::size_t size) {
  std::size_t pos = 0;
  while (pos < size) {
    const std::size_t op_pos = pos;
    const std::uint8_t op = data[pos++];
    const OpFraming f = framing_of(op);
    const std::size_t left = size - pos;
    std::uint64_t memo_index = 0;
    switch (f.arg) {
      case Arg::kUnknown: {
        char hex[8];
        std::snprintf(hex, sizeof hex, "0x%02x", op);
        return at(op_pos, std::string("unknown pickle opcode ") + hex);
      }
      case Arg::kNone:
        if (op == '.') return pos == size ? std::string() : at(op_pos, "STOP before the end of the pickle");
        break;
      case Arg::kFixed:
        if (left < f.fixed) return at(op_pos, "argument runs past the end of the pickle");
        memo_index = little_endian(data + pos, f.fixed);
        pos += f.fixed;
        break;
      case Arg::kLength1:
      case Arg::kLength4:
      case Arg::kLength8: {
        const std::size_t n = f.arg == Arg::kLength1 ? 1 : f.arg == Arg::kLength4 ? 4 : 8;
        if (left < n) return at(op_pos, "length runs past the end of the pickle");
        const std::uint64_t length = little_endian(data + pos, n);
        pos += n;
        // BINSTRING and LONG4 lengths are signed: a negative one is as wrong as a long one.
        if (length > size - pos)
          return at(op_pos, "length " + std::to_string(length) + " but " + std::to_string(size - pos) +
                                " bytes left in the pickle");
        pos += static_cast<std::size_t>(length);
        break;
      }
      case Arg::kLine:
      case Arg::kTwoLines:
        for (int line = 0; line < (f.arg == Arg::kLine ? 1 : 2); ++line) {
          const void* nl = std::memchr(data + pos, '\n', size - pos);
          if (!nl) return at(op_pos, "text argument without its newline");
          const std::size_t end = static_cast<std::size_t>(static_cast<const std::uint8_t*>(nl) - data);
          if (f.memo != Memo::kNone) {
            const std::string text(reinterpret_cast<const char*>(data + pos), end - pos);
            char* stop = nullptr;
            const unsigned long long v = std::strtoull(text.c_str(), &stop, 10);
            if (text.empty() || *stop != '\0') return at(op_pos, "memo index '" + text + "' is not a number");
            memo_index = v;
          }
          pos = end + 1;
        }
        break;
    }
    if (f.memo != Memo::kNone && memo_index >= size)
      return at(op_pos,
                "memo index " + std::to_string(memo_index) + " in a pickle of " + std::to_string(size) + " bytes");
  }
  return "no STOP at the end of the pickle";
}

namespace {

std::string read_file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FileError(path, "cannot open for reading");
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

bool is_pickle(const std::string& name) { return name.size() >= 3 && name.compare(name.size() - 3, 3, "pkl") == 0; }

void check_pickle(const std::string& path, const std::string& name, const std::uint8_t* data, std::size_t size) {
  const std::string problem = pickle_framing_problem(data, size);
  if (!problem.empty()) throw FileError(path, "checkpoint damaged: " + name + ", " + problem);
}

}  // namespace

#if HDMNET_HAVE_LIBZIP

std::string read_checked_archive(const std::string& path) {
  const auto fail = [&path](const std::string& why) {
    throw FileError(path, "not an hdmnet checkpoint (" + why + ")");
  };
  std::string bytes = read_file_bytes(path);
  zip_error_t error;
  zip_error_init(&error);
  zip_source_t* source = zip_source_buffer_create(bytes.data(), bytes.size(), 0, &error);
  zip_t* opened = source ? zip_open_from_source(source, ZIP_RDONLY | ZIP_CHECKCONS, &error) : nullptr;
  if (!opened) {
    if (source) zip_source_free(source);
    const std::string why = zip_error_strerror(&error);
    zip_error_fini(&error);
    fail("not a torch archive: " + why);
  }
  zip_error_fini(&error);
  std::unique_ptr<zip_t, void (*)(zip_t*)> zip(opened, zip_discard);  // owns the source now
  const zip_int64_t n = zip_get_num_entries(zip.get(), 0);
  if (n <= 0) fail("an empty archive");
  std::string folder, version;
  std::vector<std::uint8_t> buffer(1 << 16);
  for (zip_int64_t i = 0; i < n; ++i) {
    const char* raw_name = zip_get_name(zip.get(), static_cast<zip_uint64_t>(i), 0);
    if (!raw_name) fail(std::string("record ") + std::to_string(i) + " has no name");
    const std::string name = raw_name;
    if (i == 0) {
      const auto slash = name.find('/');
      if (slash == std::string::npos) fail("its first record, " + name + ", is not in a folder");
      folder = name.substr(0, slash + 1);
    }
    // Every record is read to its end, which checks its CRC-32; only pickles and the version are kept.
    std::unique_ptr<zip_file_t, int (*)(zip_file_t*)> file(zip_fopen_index(zip.get(), static_cast<zip_uint64_t>(i), 0),
                                                           zip_fclose);
    if (!file) throw FileError(path, "checkpoint damaged: " + name + ": " + zip_strerror(zip.get()));
    const bool keep = is_pickle(name) || name == folder + "version" || name == folder + ".data/version";
    std::vector<std::uint8_t> content;
    for (;;) {
      const zip_int64_t got = zip_fread(file.get(), buffer.data(), buffer.size());
      if (got < 0) throw FileError(path, "checkpoint damaged: " + name + ": " + zip_file_strerror(file.get()));
      if (got == 0) break;
      if (keep) content.insert(content.end(), buffer.begin(), buffer.begin() + got);
    }
    if (is_pickle(name)) check_pickle(path, name, content.data(), content.size());
    if (keep && !is_pickle(name) && version.empty()) version.assign(content.begin(), content.end());
  }
  // LibTorch refuses other versions too, but after opening the archive (the leak above).
  char* end = nullptr;
  const unsigned long long v = std::strtoull(version.c_str(), &end, 10);
  while (end && (*end == '\n' || *end == ' ')) ++end;
  if (version.empty() || !end || *end != '\0' || v < caffe2::serialize::kMinSupportedFileFormatVersion ||
      v > caffe2::serialize::kMaxSupportedFileFormatVersion)
    fail("no torch archive version LibTorch reads: '" + version.substr(0, 20) + "'");
  return bytes;
}

#else

std::string read_checked_archive(const std::string& path) {
  std::string bytes = read_file_bytes(path);
  std::istringstream in(bytes);
  caffe2::serialize::PyTorchStreamReader reader(&in);
  for (const auto& name : reader.getAllRecords()) {
    if (!is_pickle(name)) continue;
    auto [data, size] = reader.getRecord(name);
    check_pickle(path, name, static_cast<const std::uint8_t*>(data.get()), size);
  }
  return bytes;
}

#endif

}  // namespace hdmnet::model::detail
