// The one wall-clock helper of the project: the stage times that results and reports hold (RegistrationResult's
// timings and stage_times_ms, the evaluator's end-to-end times).
#pragma once

#include <chrono>

namespace hdmnet {

using SteadyClock = std::chrono::steady_clock;

/// Milliseconds from `t0` to now on the steady clock.
inline double ms_since(SteadyClock::time_point t0) {
  return std::chrono::duration<double, std::milli>(SteadyClock::now() - t0).count();
}

/// Seconds from `t0` to now on the steady clock.
inline double seconds_since(SteadyClock::time_point t0) {
  return std::chrono::duration<double>(SteadyClock::now() - t0).count();
}

/// Milliseconds from `a` to `b`.
inline double ms_between(SteadyClock::time_point a, SteadyClock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

}  // namespace hdmnet
