// The four thresholds of the verification after every estimate (methods/verification.h) and their names, in one
// place: a model's metadata and `hdmnet calibrate --verification` write them as NAME, a method's options override
// them as verify_NAME, and the calibration (eval/calibration.h) chooses them test by test.
#pragma once

#include <array>
#include <limits>

namespace hdmnet {

/// An estimate passes when overlap >= min_overlap, constraint >= min_constraint, slip_ratio < max_slip_ratio and
/// turn_ratio < max_turn_ratio. The defaults decline nothing.
struct VerificationThresholds {
  double min_overlap = 0.0;
  double min_constraint = 0.0;
  double max_slip_ratio = std::numeric_limits<double>::infinity();
  double max_turn_ratio = std::numeric_limits<double>::infinity();
};

/// One threshold: the test it belongs to ("overlap"), its name ("min_overlap") and its field.
struct VerificationThreshold {
  const char* test;
  const char* name;
  double VerificationThresholds::*value;
};

inline constexpr std::array<VerificationThreshold, 4> kVerificationThresholds{{
    {"overlap", "min_overlap", &VerificationThresholds::min_overlap},
    {"slip", "max_slip_ratio", &VerificationThresholds::max_slip_ratio},
    {"turn", "max_turn_ratio", &VerificationThresholds::max_turn_ratio},
    {"constraint", "min_constraint", &VerificationThresholds::min_constraint},
}};

}  // namespace hdmnet
