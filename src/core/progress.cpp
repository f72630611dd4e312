#include "hdmnet/core/progress.h"

#include <unistd.h>

#include <cmath>

#include "hdmnet/core/timing.h"

namespace hdmnet {

std::string format_duration(double s) {
  if (!std::isfinite(s) || s < 0) return "?";
  char buf[32];
  const long t = std::lround(s);
  if (t >= 3600)
    std::snprintf(buf, sizeof buf, "%ldh%02ldm", t / 3600, (t / 60) % 60);
  else if (t >= 60)
    std::snprintf(buf, sizeof buf, "%ldm%02lds", t / 60, t % 60);
  else
    std::snprintf(buf, sizeof buf, "%lds", t);
  return buf;
}

ProgressBar::ProgressBar(std::string label, std::size_t total, double plain_interval_s, std::size_t initial)
    : label_(std::move(label)),
      total_(total),
      plain_interval_s_(plain_interval_s),
      initial_(initial),
      terminal_(::isatty(STDERR_FILENO) == 1),
      start_(SteadyClock::now()),
      last_draw_(start_ - std::chrono::hours(1)) {}

ProgressBar::~ProgressBar() {
  if (!finished_) finish(last_status_);
}

void ProgressBar::update(std::size_t done, const std::string& status) {
  std::lock_guard<std::mutex> lock(mutex_);
  last_done_ = done;
  last_status_ = status;
  if (seconds_since(last_draw_) < (terminal_ ? 0.1 : plain_interval_s_)) return;
  last_draw_ = SteadyClock::now();
  draw(done, status, false);
}

void ProgressBar::finish(const std::string& status) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (finished_) return;
  finished_ = true;
  draw(total_ ? total_ : last_done_, status.empty() ? last_status_ : status, true);
}

void ProgressBar::draw(std::size_t done, const std::string& status, bool final) {
  const double elapsed = seconds_since(start_);
  const std::size_t done_now = done > initial_ ? done - initial_ : 0;  // by this process
  const double rate = elapsed > 0 ? static_cast<double>(done_now) / elapsed : 0.0;
  const double eta = (total_ && rate > 0) ? static_cast<double>(total_ - std::min(done, total_)) / rate : NAN;
  std::string bar;
  if (terminal_ && total_) {
    const int width = 28;
    const int fill = static_cast<int>(width * std::min(1.0, static_cast<double>(done) / static_cast<double>(total_)));
    bar = "[" + std::string(fill, '#') + std::string(width - fill, '.') + "] ";
  }
  char counts[96];
  if (total_)
    std::snprintf(counts, sizeof counts, "%zu/%zu (%.0f%%) %.2f/s", done, total_,
                  100.0 * static_cast<double>(done) / static_cast<double>(total_), rate);
  else
    std::snprintf(counts, sizeof counts, "%zu %.2f/s", done, rate);
  const std::string timing = final ? " in " + format_duration(elapsed) : " ETA " + format_duration(eta);
  const std::string line = label_ + " " + bar + counts + timing + (status.empty() ? "" : "  " + status);
  if (terminal_)
    std::fprintf(stderr, "\r\033[K%s%s", line.c_str(), final ? "\n" : "");
  else
    std::fprintf(stderr, "%s\n", line.c_str());
  std::fflush(stderr);
}

}  // namespace hdmnet
