// Errors thrown by the library. Library code throws; only `main` decides the exit code.
#pragma once

#include <stdexcept>
#include <string>

namespace hdmnet {

/// Any failure the library reports: bad input, unreadable files, invalid options.
/// The message always names what was wrong and, for files, the path (and line where there is one).
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

/// The input file (or its content) is invalid. `path` and `line` (1-based, 0 = none) are part of the message.
class FileError : public Error {
 public:
  FileError(const std::string& path, const std::string& problem, int line = 0)
      : Error(path + (line > 0 ? ":" + std::to_string(line) : std::string()) + ": " + problem),
        path_(path),
        line_(line) {}
  const std::string& path() const { return path_; }
  int line() const { return line_; }

 private:
  std::string path_;
  int line_;
};

}  // namespace hdmnet
