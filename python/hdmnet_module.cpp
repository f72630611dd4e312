// `import hdmnet`: scans in and out as NumPy arrays, registration by any method of this build (HDMNet, HDMNet + ICP,
// the classical ones), with the GIL released while a registration runs: one Registration may serve several Python
// threads at once.
#include <dlfcn.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <thread>

#include "hdmnet/core/error.h"
#include "hdmnet/core/timing.h"
#include "hdmnet/io/io.h"
#include "hdmnet/methods/default_registry.h"
#include "hdmnet/model/hdmnet_registration.h"
#include "hdmnet/registration/registration.h"
#include "hdmnet/version.h"

namespace py = pybind11;
namespace fs = std::filesystem;

namespace {

using FloatArray = py::array_t<float, py::array::c_style | py::array::forcecast>;

// The shipped model beside this module: build/python/ -> models/ of the checkout; installed under
// PREFIX/lib/python3/dist-packages -> PREFIX/share/hdmnet/models; then the configured install folder.
// With a sensor (kitti, nuscenes or a profile's name): the shipped model for it, '' when none is shipped.
std::string shipped_model(const std::string& sensor = "kitti") {
  std::vector<fs::path> dirs;
  Dl_info info{};
  if (dladdr(reinterpret_cast<void*>(&shipped_model), &info) && info.dli_fname) {
    const fs::path here = fs::path(info.dli_fname).parent_path();
    dirs.push_back(here / ".." / ".." / "models");
    dirs.push_back(here / ".." / ".." / ".." / "share" / "hdmnet" / "models");
  }
  dirs.emplace_back(HDMNET_INSTALL_MODEL_DIR);
  return hdmnet::model::find_shipped_model(dirs, hdmnet::model::shipped_model_name(sensor));
}

// N x 3 (x y z) or N x 4 (x y z intensity) float array -> PointCloud.
hdmnet::PointCloud to_cloud(const FloatArray& a, const char* what) {
  if (a.ndim() != 2 || (a.shape(1) != 3 && a.shape(1) != 4)) {
    std::string shape;
    for (py::ssize_t d = 0; d < a.ndim(); ++d) shape += (d ? " x " : "") + std::to_string(a.shape(d));
    throw py::value_error(std::string(what) + " must be an N x 3 or N x 4 float array, got " +
                          (shape.empty() ? "a scalar" : shape));
  }
  const auto n = static_cast<std::size_t>(a.shape(0)), c = static_cast<std::size_t>(a.shape(1));
  hdmnet::PointCloud cloud;
  cloud.xyz.resize(n);
  if (c == 4) cloud.intensity.resize(n);
  const float* p = a.data();
  for (std::size_t i = 0; i < n; ++i) {
    cloud.xyz[i] = Eigen::Vector3f(p[c * i], p[c * i + 1], p[c * i + 2]);
    if (c == 4) cloud.intensity[i] = p[c * i + 3];
  }
  const std::size_t bad = hdmnet::geometry::count_non_finite(cloud);
  if (bad) throw py::value_error(std::string(what) + " has " + std::to_string(bad) + " non-finite points");
  if (n == 0) throw py::value_error(std::string(what) + " has no points");
  return cloud;
}

// PointCloud -> N x 4 (x y z intensity; intensity 0 when the file had none).
py::array_t<float> to_array(const hdmnet::PointCloud& cloud) {
  py::array_t<float> out({static_cast<py::ssize_t>(cloud.size()), static_cast<py::ssize_t>(4)});
  float* p = out.mutable_data();
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    p[4 * i] = cloud.xyz[i].x();
    p[4 * i + 1] = cloud.xyz[i].y();
    p[4 * i + 2] = cloud.xyz[i].z();
    p[4 * i + 3] = cloud.has_intensity() ? cloud.intensity[i] : 0.0f;
  }
  return out;
}

struct Result {
  py::array_t<double> T_target_source;
  bool valid = false;
  bool declined = false;
  double confidence = 0;
  std::string message;
  std::string warning;
  std::string method;
  std::map<std::string, double> timings_ms;
  std::map<std::string, double> verification;
};

// One method, built once (HDMNet loads its weights here) and run on any number of pairs.
class Registration {
 public:
  Registration(const std::string& method, const std::optional<std::string>& model,
               const std::optional<std::string>& refine, bool robust, uint64_t seed, int threads,
               const std::map<std::string, std::string>& options) {
    name_ = method;
    if (robust || refine) {
      if (method != "hdmnet")
        throw py::value_error(std::string(robust ? "robust=True" : "refine=") +
                              " applies to method 'hdmnet' (as hdmnet_robust, hdmnet_icp or hdmnet_icp_fast), not '" +
                              method + "'");
      try {
        name_ = hdmnet::hdmnet_method_name(refine.value_or("none"), robust);
      } catch (const hdmnet::Error& e) {
        throw py::value_error(e.what());
      }
    }
    const hdmnet::MethodRegistry registry = hdmnet::default_method_registry();
    hdmnet::MethodConfig config = hdmnet::front_end_config(
        seed, threads > 0 ? threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency())), options);
    if (hdmnet::method_uses_model(name_)) {
      if (model && options.count("model")) throw py::value_error("model given twice (model= and options['model'])");
      if (!options.count("model")) config.settings["model"] = model ? *model : shipped_model();
    } else if (model) {
      throw py::value_error("model= is for method 'hdmnet', not '" + name_ + "'");
    }
    const auto t0 = hdmnet::SteadyClock::now();
    {
      py::gil_scoped_release release;
      method_ = registry.create(name_, config);
    }
    load_ms_ = hdmnet::ms_since(t0);
  }

  Result run(const FloatArray& source, const FloatArray& target) {
    const hdmnet::PointCloud s = to_cloud(source, "source"), t = to_cloud(target, "target");
    hdmnet::RegistrationResult r;
    {
      py::gil_scoped_release release;
      r = hdmnet::register_scans(*method_, s, t);
    }
    Result out;
    out.T_target_source = py::array_t<double>({4, 4});
    auto m = out.T_target_source.mutable_unchecked<2>();
    const Eigen::Matrix4d M = r.T_target_source.matrix();
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) m(i, j) = M(i, j);
    out.valid = r.valid;
    out.declined = r.declined;
    out.confidence = r.confidence;
    out.message = r.message;
    out.warning = r.warning;
    out.method = name_;
    for (const auto& [k, ms] : hdmnet::timing_values(r.timings)) out.timings_ms[k] = ms;
    for (const auto& [k, value] : hdmnet::verification_values(r.verification)) out.verification[k] = value;
    if (r.verification.measured) out.verification["passed"] = r.verification.reason.empty() ? 1.0 : 0.0;
    return out;
  }

  const std::string& name() const { return name_; }
  double load_ms() const { return load_ms_; }

 private:
  std::string name_;
  std::unique_ptr<hdmnet::RegistrationMethod> method_;
  double load_ms_ = 0;
};

}  // namespace

PYBIND11_MODULE(hdmnet, m) {
  m.doc() = "hdmnet: large-scale outdoor LiDAR registration with HDMNet (Xue, Lu, Chen, WACV 2024)";
  m.attr("__version__") = HDMNET_VERSION;
  // pybind11 tries the translators last-registered first: the derived FileError after its base.
  py::register_exception<hdmnet::Error>(m, "Error", PyExc_RuntimeError);
  py::register_exception<hdmnet::FileError>(m, "FileError", PyExc_OSError);

  m.def(
      "read_point_cloud",
      [](const std::string& path) {
        hdmnet::PointCloud c;
        {
          py::gil_scoped_release release;
          c = hdmnet::io::read_point_cloud(path);
        }
        return to_array(c);
      },
      py::arg("path"),
      "Reads a scan (KITTI .bin, nuScenes .pcd.bin, PCD, PLY) as an N x 4 float32 array: x, y, z, intensity "
      "(0 where the file has none).");

  m.def(
      "methods",
      [] {
        const hdmnet::MethodRegistry r = hdmnet::default_method_registry();
        std::vector<std::pair<std::string, std::string>> out;
        for (const auto& n : r.names()) out.emplace_back(n, r.label(n));
        return out;
      },
      "The methods of this build as (name, label) pairs: identity, icp_p2p, icp_p2pl, fgr, ransac, hdmnet, "
      "hdmnet_icp.");

  m.def("shipped_model", &shipped_model, py::arg("sensor") = "kitti",
        "Path of the shipped HDMNet checkpoint for a sensor (kitti: HDL-64E; nuscenes: HDL-32E; or a sensor "
        "profile's name), or '' when none is installed. A model registers its sensor's scans in their own axes.");

  // LibTorch's thread count (it may default to 1) and Open3D's log level are process-wide: set once, here, never
  // inside a registration, so that registrations may run from several Python threads at once.
  hdmnet::configure_libraries(0);
  m.def(
      "set_num_threads", [](int n) { hdmnet::configure_libraries(n); }, py::arg("threads"),
      "The network's (LibTorch's) process-wide thread count, every core from import on (0 = every core), like "
      "torch.set_num_threads: set it before registering. A Registration's own `threads` are the OpenMP threads of "
      "its classical stages (ICP, FPFH, RANSAC) in each call.");

  py::class_<Result>(m, "Result", "A registration: T_target_source maps source points into the target frame.")
      .def_readonly("T_target_source", &Result::T_target_source, "4 x 4 float64 array")
      .def_readonly("valid", &Result::valid, "False when the method failed (T is then not an estimate)")
      .def_readonly("declined", &Result::declined,
                    "valid is False, yet T_target_source is the estimate, declined as untrustworthy (HDMNet: "
                    "confidence below the model's calibrated threshold)")
      .def_readonly("confidence", &Result::confidence,
                    "HDMNet: mean layer-1 correspondence confidence; ICP: fitness; RANSAC: inlier ratio")
      .def_readonly("message", &Result::message, "Why it is not valid, or notes")
      .def_readonly("warning", &Result::warning,
                    "About the input, whatever the result (scans of another sensor than the model's); '' when none")
      .def_readonly("method", &Result::method)
      .def_readonly("timings_ms", &Result::timings_ms,
                    "preprocess, network, refine, fallback, verification, method, end_to_end (as hdmnet register "
                    "--json)")
      .def_readonly("verification", &Result::verification,
                    "The check after the estimate (HDMNet methods): overlap, constraint, slip_ratio, slip_m, "
                    "turn_ratio, turn_deg, passed (1 or 0); empty when none ran")
      .def("__repr__", [](const Result& r) {
        return "<hdmnet.Result " + r.method + " valid=" + (r.valid ? "True" : "False") +
               " confidence=" + std::to_string(r.confidence) + ">";
      });

  py::class_<Registration>(m, "Registration",
                           "A registration method built once (HDMNet loads its weights) for many pairs.")
      .def(py::init<const std::string&, const std::optional<std::string>&, const std::optional<std::string>&, bool,
                    uint64_t, int, const std::map<std::string, std::string>&>(),
           py::arg("method") = "hdmnet", py::arg("model") = py::none(), py::arg("refine") = py::none(),
           py::arg("robust") = false, py::arg("seed") = 0, py::arg("threads") = 0,
           py::arg("options") = std::map<std::string, std::string>{},
           "method: a name of hdmnet.methods(); model: an HDMNet checkpoint (default: the shipped one); refine: None "
           "or 'icp' / 'icp_fast' (hdmnet_icp / hdmnet_icp_fast); robust: the robust mode (hypotheses of sampling and "
           "yaw, RANSAC when none is valid and verified); "
           "threads: OpenMP threads of the classical stages in each call, 0 = every core (the network's: "
           "hdmnet.set_num_threads); options: the method's settings, as `hdmnet eval --method-option`.")
      .def("register", &Registration::run, py::arg("source"), py::arg("target"),
           "Registers two raw N x 3 / N x 4 float arrays (voxelised and sampled as the method expects).")
      .def_property_readonly("method", &Registration::name)
      .def_property_readonly("load_ms", &Registration::load_ms);

  m.def(
      "register",
      [](const FloatArray& source, const FloatArray& target, const std::optional<std::string>& model,
         const std::optional<std::string>& refine, bool robust, const std::string& method, uint64_t seed, int threads) {
        Registration reg(method, model, refine, robust, seed, threads, {});
        return reg.run(source, target);
      },
      py::arg("source"), py::arg("target"), py::arg("model") = py::none(), py::arg("refine") = py::none(),
      py::arg("robust") = false, py::arg("method") = "hdmnet", py::arg("seed") = 0, py::arg("threads") = 0,
      "T_target_source of two scans (N x 3 or N x 4 float arrays) with HDMNet (refine='icp' or 'icp_fast': refined by "
      "ICP) or a "
      "classical method by name. For many pairs, build an hdmnet.Registration once.");
}
