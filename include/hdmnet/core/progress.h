// Progress for long work: a bar with rate and ETA on a terminal, plain periodic lines otherwise (logs, CI).
#pragma once

#include <cstddef>
#include <cstdio>
#include <mutex>
#include <string>

#include "hdmnet/core/timing.h"

namespace hdmnet {

class ProgressBar {
 public:
  /// `total` units of work (0 = unknown); writes to stderr. `plain_interval_s`: seconds between plain lines.
  /// `initial`: units already done before this process started (a resumed run): they count towards the total, not
  /// towards the rate and the ETA.
  ProgressBar(std::string label, std::size_t total, double plain_interval_s = 10.0, std::size_t initial = 0);
  ~ProgressBar();  ///< finishes the line
  /// Sets the number of finished units and an optional status text (e.g. "loss 0.31 recall 98.2%").
  /// Thread-safe; redraws at most 10 times a second.
  void update(std::size_t done, const std::string& status = "");
  void finish(const std::string& status = "");
  bool is_terminal() const { return terminal_; }

 private:
  void draw(std::size_t done, const std::string& status, bool final);
  std::string label_;
  std::size_t total_;
  double plain_interval_s_;
  std::size_t initial_;
  bool terminal_;
  bool finished_ = false;
  SteadyClock::time_point start_, last_draw_;
  std::size_t last_done_ = 0;
  std::string last_status_;
  std::mutex mutex_;
};

/// "1h02m", "3m05s", "12s".
std::string format_duration(double seconds);

}  // namespace hdmnet
