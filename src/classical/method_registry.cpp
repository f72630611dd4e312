// The classical methods' registry entries and the ICP refinement wrapper (include/hdmnet/classical/registry.h).
#include "hdmnet/classical/registry.h"

#include <algorithm>

#include "hdmnet/classical/methods.h"
#include "hdmnet/core/timing.h"

namespace hdmnet {

namespace {

ClassicalCommonOptions common_options(const MethodConfig& c) {
  ClassicalCommonOptions o;
  o.preprocess = c.preprocess;
  o.num_threads = c.num_threads;
  return o;
}

// Every option below is also a --method-option key (e.g. ransac.max_iterations=50000); defaults come from the
// option structs, so that the documented defaults and the CLI's cannot drift apart.
FpfhOptions read_fpfh(MethodConfig& c) {
  FpfhOptions f;
  f.normals_radius_m = c.get_double("normals_radius_m", f.normals_radius_m);
  f.normals_max_nn = c.get_int("normals_max_nn", f.normals_max_nn);
  f.feature_radius_m = c.get_double("feature_radius_m", f.feature_radius_m);
  f.feature_max_nn = c.get_int("feature_max_nn", f.feature_max_nn);
  return f;
}

IcpMethodOptions read_icp(MethodConfig& c, bool plane) {
  IcpMethodOptions o;
  IcpOptions& i = o.icp;
  i.max_correspondence_distance_m = c.get_double("max_correspondence_distance_m", i.max_correspondence_distance_m);
  i.max_iterations = c.get_int("max_iterations", i.max_iterations);
  i.relative_fitness = c.get_double("relative_fitness", i.relative_fitness);
  i.relative_rmse = c.get_double("relative_rmse", i.relative_rmse);
  if (plane) {
    i.normals_radius_m = c.get_double("normals_radius_m", i.normals_radius_m);
    i.normals_max_nn = c.get_int("normals_max_nn", i.normals_max_nn);
  }
  return o;
}

FgrMethodOptions read_fgr(MethodConfig& c) {
  FgrMethodOptions o;
  o.features = read_fpfh(c);
  o.max_correspondence_distance_m = c.get_double("max_correspondence_distance_m", o.max_correspondence_distance_m);
  o.iterations = c.get_int("iterations", o.iterations);
  o.division_factor = c.get_double("division_factor", o.division_factor);
  o.tuple_scale = c.get_double("tuple_scale", o.tuple_scale);
  o.max_tuple_count = c.get_int("max_tuple_count", o.max_tuple_count);
  o.tuple_test = c.get_bool("tuple_test", o.tuple_test);
  o.fitness_distance_m = c.get_double("fitness_distance_m", o.fitness_distance_m);
  return o;
}

RansacMethodOptions read_ransac(MethodConfig& c) {
  RansacMethodOptions o;
  o.features = read_fpfh(c);
  o.matching.mutual = c.get_bool("mutual", o.matching.mutual);
  o.matching.min_mutual_matches =
      static_cast<std::size_t>(c.get_int("min_mutual_matches", static_cast<int>(o.matching.min_mutual_matches)));
  o.matching.search_eps = c.get_double("search_eps", o.matching.search_eps);
  o.max_correspondence_distance_m = c.get_double("max_correspondence_distance_m", o.max_correspondence_distance_m);
  o.ransac_n = c.get_int("ransac_n", o.ransac_n);
  o.max_iterations = c.get_int("max_iterations", o.max_iterations);
  o.confidence = c.get_double("confidence", o.confidence);
  o.edge_length_ratio = c.get_double("edge_length_ratio", o.edge_length_ratio);
  o.seed = c.seed;
  return o;
}

// A registration refined by ICP (`--refine icp`, reported as its own row, e.g. hdmnet_icp): ICP converges only from
// inside a basin of about a metre and a few degrees, so it turns a coarse-but-right estimate into a precise one and
// cannot rescue a wrong one.
class RefinedMethod : public RegistrationMethod {
 public:
  RefinedMethod(std::string name, std::unique_ptr<RegistrationMethod> base, geometry::PreprocessOptions preprocess,
                RefinementOptions refinement)
      : name_(std::move(name)), base_(std::move(base)), preprocess_(preprocess), refinement_(std::move(refinement)) {
    if (refinement_.distances_m.empty()) throw Error(name_ + ": the refinement needs at least one distance");
    const geometry::PreprocessOptions b = base_->preprocessing();
    if (b.voxel_size_m != preprocess_.voxel_size_m)
      throw Error(name_ + ": the base method voxelises at " + std::to_string(b.voxel_size_m) +
                  " m, the refinement at " + std::to_string(preprocess_.voxel_size_m) + " m; they must agree");
  }
  std::string name() const override { return name_; }
  std::string variant() const override { return base_->variant(); }
  std::string check_scan(const PointCloud& raw_scan) const override { return base_->check_scan(raw_scan); }
  geometry::PreprocessOptions preprocessing() const override { return preprocess_; }

  RegistrationResult register_pair(const PointCloud& source, const PointCloud& target) override {
    const auto t0 = SteadyClock::now();
    const geometry::PreprocessOptions b = base_->preprocessing();
    RegistrationResult coarse;
    if (b.num_points > 0 && (source.size() != b.num_points || target.size() != b.num_points)) {
      geometry::PreprocessOptions sample_only = b;
      sample_only.voxel_size_m = 0;  // the input is voxelised already
      const geometry::PreparedPair sub = prepare_pair(source, target, sample_only);
      coarse = base_->register_pair(sub.source, sub.target);
    } else
      coarse = base_->register_pair(source, target);
    const double base_ms = ms_since(t0);
    if (!coarse.valid) return coarse;
    RegistrationResult r = refine_registration(source, target, coarse.T_target_source, refinement_, preprocess_.seed);
    if (!r.valid) {
      coarse.message = "ICP refinement found no correspondences; the base estimate is returned";
      return coarse;
    }
    r.stage_times_ms[base_->name()] = base_ms;
    r.timings.network_ms = coarse.timings.network_ms;
    r.timings.refinement_ms = ms_since(t0) - base_ms;
    r.timings.method_ms = ms_since(t0);
    return r;
  }

 private:
  std::string name_;
  std::unique_ptr<RegistrationMethod> base_;
  geometry::PreprocessOptions preprocess_;
  RefinementOptions refinement_;
};

}  // namespace

RegistrationResult refine_registration(const PointCloud& source, const PointCloud& target, const Transform& T0,
                                       const RefinementOptions& refinement, uint64_t seed) {
  if (refinement.distances_m.empty()) throw Error("the refinement needs at least one distance");
  auto subsample = [](const PointCloud& c, std::size_t n, uint64_t s) {
    return n == 0 || n >= c.size() ? c : random_sample(c, n, s);
  };
  const PointCloud s = subsample(source, refinement.source_points, seed + 11);
  const PointCloud t = subsample(target, refinement.target_points, seed + 12);
  if (refinement.kind == RefinementOptions::Kind::kGeneralized) {
    IcpOptions o = refinement.icp;
    o.max_correspondence_distance_m = refinement.distances_m.front();
    return icp_generalized(s, t, T0, o);
  }
  return icp_point_to_plane_multiscale(s, t, T0, refinement.distances_m, refinement.icp);
}

RefinementOptions::Kind parse_refinement_kind(const std::string& name) {
  if (name == "p2pl") return RefinementOptions::Kind::kPointToPlane;
  if (name == "gicp") return RefinementOptions::Kind::kGeneralized;
  throw Error("refinement kind must be p2pl or gicp, got '" + name + "'");
}

std::unique_ptr<RegistrationMethod> make_refined_method(const std::string& name,
                                                        std::unique_ptr<RegistrationMethod> base,
                                                        const geometry::PreprocessOptions& preprocess,
                                                        const RefinementOptions& refinement) {
  if (!base) throw Error(name + ": no base method");
  return std::make_unique<RefinedMethod>(name, std::move(base), preprocess, refinement);
}

RefinementOptions fast_refinement() {
  RefinementOptions f;
  f.source_points = 2048;
  f.target_points = 8192;
  f.icp.relative_fitness = f.icp.relative_rmse = 1e-4;
  return f;
}

void add_refined_method(MethodRegistry& r, const std::string& name, const std::string& label, const std::string& base,
                        const RefinementOptions& defaults) {
  MethodFactory base_factory = r.factory(base);
  r.add(name, label, [name, base_factory, defaults](MethodConfig& c) -> std::unique_ptr<RegistrationMethod> {
    RefinementOptions f = defaults;
    f.kind = parse_refinement_kind(
        c.get_string("icp_kind", f.kind == RefinementOptions::Kind::kGeneralized ? "gicp" : "p2pl"));
    f.source_points =
        static_cast<std::size_t>(std::max(0, c.get_int("icp_source_points", static_cast<int>(f.source_points))));
    f.target_points =
        static_cast<std::size_t>(std::max(0, c.get_int("icp_target_points", static_cast<int>(f.target_points))));
    IcpOptions& icp = f.icp;
    icp.max_iterations = c.get_int("icp_max_iterations", icp.max_iterations);
    icp.relative_fitness = icp.relative_rmse = c.get_double("icp_relative", icp.relative_fitness);
    icp.normals_radius_m = c.get_double("icp_normals_radius_m", icp.normals_radius_m);
    icp.num_threads = c.num_threads;
    return make_refined_method(name, base_factory(c), c.preprocess, f);
  });
}

void add_classical_methods(MethodRegistry& r) {
  r.add("identity", "Identity", [](MethodConfig& c) { return make_identity_method(common_options(c)); });
  r.add("icp_p2p", "ICP (point-to-point)",
        [](MethodConfig& c) { return make_icp_p2p_method(common_options(c), read_icp(c, false)); });
  r.add("icp_p2pl", "ICP (point-to-plane)",
        [](MethodConfig& c) { return make_icp_p2pl_method(common_options(c), read_icp(c, true)); });
  r.add("fgr", "FGR", [](MethodConfig& c) { return make_fgr_method(common_options(c), read_fgr(c)); });
  r.add("ransac", "RANSAC (FPFH)",
        [](MethodConfig& c) { return make_ransac_method(common_options(c), read_ransac(c)); });
}

}  // namespace hdmnet
