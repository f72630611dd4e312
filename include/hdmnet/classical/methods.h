// The classical baselines of the paper's Table 1 behind the one RegistrationMethod interface: identity (a sanity
// row), point-to-point and point-to-plane ICP started from the identity, FGR and RANSAC on FPFH features.
// Every option has a default for outdoor scans voxelised at 0.3 m; units are in the names.
#pragma once

#include <memory>

#include "hdmnet/classical/features.h"
#include "hdmnet/classical/icp.h"
#include "hdmnet/registration/registration.h"

namespace hdmnet {

/// ICP baselines, started from the identity as in the paper: they fail when the scans are far apart, and that is
/// the expected result.
struct IcpMethodOptions {
  IcpOptions icp{/*max_correspondence_distance_m=*/1.0, /*max_iterations=*/100};
};

/// Fast Global Registration (Zhou, Park, Koltun, ECCV 2016) on FPFH correspondences, Open3D's implementation.
struct FgrMethodOptions {
  FpfhOptions features;
  /// Final scale of the Geman-McClure kernel, metres (absolute scale): residuals well beyond it are ignored.
  /// 1.5 voxels: FPFH correspondences are good to about a voxel.
  double max_correspondence_distance_m = 0.45;
  int iterations = 64;
  double division_factor = 1.4;  ///< the kernel scale shrinks by this factor every few iterations
  double tuple_scale = 0.95;     ///< tuple test: edge length ratios must agree within this
  int max_tuple_count = 1000;
  bool tuple_test = true;
  /// The fitness reported as confidence: fraction of source points within this of a target point, metres.
  double fitness_distance_m = 0.45;
};

/// RANSAC on mutual nearest-neighbour FPFH matches (the paper's RANSAC used learned FCGF features instead).
struct RansacMethodOptions {
  FpfhOptions features;
  FeatureMatchOptions matching;
  /// Inlier threshold, metres: 1.5 voxels.
  double max_correspondence_distance_m = 0.45;
  int ransac_n = 3;                ///< correspondences per hypothesis
  int max_iterations = 100000;     ///< iteration cap
  double confidence = 0.999;       ///< stop once this probability of having drawn an all-inlier sample is reached
  double edge_length_ratio = 0.9;  ///< pre-check: sampled edges must have similar lengths in both clouds
  uint64_t seed = 0;               ///< mixed with the clouds' content, so each pair has its own fixed seed
};

/// Options shared by all classical methods: how the harness prepares their input, and their thread count.
struct ClassicalCommonOptions {
  geometry::PreprocessOptions
      preprocess;       ///< voxel 0.3 m, 16384 points: the network's input, so the comparison is fair
  int num_threads = 0;  ///< OpenMP threads inside Open3D; 0 leaves OpenMP's setting alone
};

std::unique_ptr<RegistrationMethod> make_identity_method(const ClassicalCommonOptions& common = {});
std::unique_ptr<RegistrationMethod> make_icp_p2p_method(const ClassicalCommonOptions& common = {},
                                                        const IcpMethodOptions& options = {});
std::unique_ptr<RegistrationMethod> make_icp_p2pl_method(const ClassicalCommonOptions& common = {},
                                                         const IcpMethodOptions& options = {});
std::unique_ptr<RegistrationMethod> make_fgr_method(const ClassicalCommonOptions& common = {},
                                                    const FgrMethodOptions& options = {});
std::unique_ptr<RegistrationMethod> make_ransac_method(const ClassicalCommonOptions& common = {},
                                                       const RansacMethodOptions& options = {});

}  // namespace hdmnet
