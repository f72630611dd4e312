// Atomic file writes: content goes to a temporary file beside the target, which is renamed over the target only
// when everything was written and flushed. A failure (or an exception) removes the temporary file and leaves any
// existing target untouched.
#pragma once

#include <fstream>
#include <string>

namespace hdmnet::io {

class AtomicFile {
 public:
  /// Opens `<path>.tmp-<pid>-<n>` for writing (binary); throws FileError when it cannot.
  explicit AtomicFile(std::string path);
  ~AtomicFile();  ///< removes the temporary file unless commit() succeeded
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  std::ostream& stream() { return out_; }
  /// Flushes, checks the stream, fsyncs and renames over the target; throws FileError on any failure.
  void commit();
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::string temp_path_;
  std::ofstream out_;
  bool committed_ = false;
};

/// Writes `content` to `path` atomically.
void write_file_atomically(const std::string& path, const std::string& content);

}  // namespace hdmnet::io
