// A file's content fingerprint: what an evaluation records beside a model's path, so that results computed with
// other weights under the same file name are never resumed as if they were this file's.
#pragma once

#include <string>

namespace hdmnet::io {

/// "fnv1a64:<16 hex digits>:<size in bytes>" of the file's bytes (FNV-1a, 64 bit: stable across machines and
/// compilers, unlike std::hash). Throws FileError when the file cannot be read.
std::string file_fingerprint(const std::string& path);

}  // namespace hdmnet::io
