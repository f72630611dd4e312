// Small text-parsing helpers for the line-based formats (private to hdmnet_core).
#pragma once

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "hdmnet/core/error.h"

namespace hdmnet::io::detail {

inline std::vector<std::string> split_ws(const std::string& line) {
  std::vector<std::string> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    std::size_t j = i;
    while (j < line.size() && !std::isspace(static_cast<unsigned char>(line[j]))) ++j;
    if (j > i) out.emplace_back(line.substr(i, j - i));
    i = j;
  }
  return out;
}

/// Parses a finite double or throws FileError naming the file, line and token.
inline double parse_double(const std::string& token, const std::string& path, int line) {
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(token.c_str(), &end);
  if (token.empty() || end != token.c_str() + token.size() || errno == ERANGE)
    throw FileError(path, "'" + token + "' is not a number", line);
  if (!std::isfinite(v)) throw FileError(path, "'" + token + "' is not a finite number", line);
  return v;
}

/// Opens a text file for reading or throws FileError("no such file" / "cannot open").
inline std::ifstream open_text(const std::string& path) {
  std::ifstream in(path);
  if (!in) {
    throw FileError(path, errno == ENOENT ? "no such file" : std::string("cannot open: ") + std::strerror(errno));
  }
  return in;
}

}  // namespace hdmnet::io::detail
