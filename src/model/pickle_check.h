#pragma once
// A check of a torch archive's pickles before LibTorch unpickles them (private to the model library).
// LibTorch 1.13's unpickler trusts the pickle: a damaged string length makes it allocate and clear gigabytes, and a
// damaged memo index (LONG_BINPUT) makes it grow its memo table to that index, 16 GB for one flipped byte (both found
// by fuzz_checkpoint). Here every opcode's framing is checked against the bytes the pickle really has.

#include <cstddef>
#include <cstdint>
#include <string>

namespace hdmnet::model::detail {

// Empty when the pickle is well framed: every opcode is one of pickle's (protocols 0-5), every length-prefixed or
// line-terminated argument lies inside the data, every memo index is below the pickle's size in bytes (a pickler
// numbers its memo entries from 0, at most one per opcode), and it ends with STOP. Otherwise what is wrong and where.
std::string pickle_framing_problem(const std::uint8_t* data, std::size_t size);

// Reads the whole torch archive at `path` into memory before LibTorch reads it, and throws FileError naming the file,
// the record and the problem unless: it is a zip archive whose records all read back with their CRC-32 (libzip), the
// first record lies in a folder (LibTorch's archive name), a version record holds a format version LibTorch reads, and
// every pickle (*.pkl, *.debug_pkl) is well framed (pickle_framing_problem). LibTorch 1.13's zip reader leaks its zip
// state
// (~50 kB) when it refuses an archive after opening it (found by fuzz_checkpoint): so it only sees archives that pass.
// Without libzip (HDMNET_HAVE_LIBZIP 0: the train-only build on machines without Debian's packages) the records are
// read through LibTorch's reader and only the pickles are checked.
// Returns the archive's bytes, read once: LibTorch then reads exactly the bytes that were checked (not the file again).
std::string read_checked_archive(const std::string& path);

}  // namespace hdmnet::model::detail
