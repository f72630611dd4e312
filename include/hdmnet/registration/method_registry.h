// The registry of registration methods by name (--methods icp_p2p,ransac,hdmnet), as factories. It lives in core,
// below every method library, so that each adds its own methods without the evaluator knowing them:
//
//   add_classical_methods(r);  // hdmnet_classical: identity, icp_p2p, icp_p2pl, fgr, ransac
//   add_model_methods(r);      // hdmnet_model: hdmnet
//
// default_method_registry() (hdmnet_methods, include/hdmnet/methods/default_registry.h) composes them; the evaluator
// takes any registry.
#pragma once

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "hdmnet/core/error.h"
#include "hdmnet/geometry/preprocess.h"
#include "hdmnet/registration/registration.h"

namespace hdmnet {

/// What a factory gets: the input preparation the dataset calls for, the thread budget, a seed, and the user's
/// settings for this method (from `--method-option NAME.KEY=VALUE`, KEY -> VALUE). Every get_*() records the value it
/// resolved (given or default) so that runs can save their resolved options; settings no factory asked for are
/// reported as unknown.
class MethodConfig {
 public:
  geometry::PreprocessOptions
      preprocess;  ///< the dataset's default input (voxel 0.3 m; 16384 KITTI / 8192 nuScenes points)
  /// OpenMP threads of the method's own work in one register_pair call (Open3D's ICP, FPFH and RANSAC, the
  /// verification); LibTorch's intra-op count is process-wide, set once (configure_libraries).
  int num_threads = 1;
  uint64_t seed = 0;
  std::map<std::string, std::string> settings;

  double get_double(const std::string& key, double fallback) {
    const auto it = settings.find(key);
    if (it == settings.end()) return record(key, fallback);
    char* end = nullptr;
    const double v = std::strtod(it->second.c_str(), &end);
    if (it->second.empty() || *end != '\0') bad(key, it->second, "a number");
    return record(key, v);
  }
  int get_int(const std::string& key, int fallback) {
    const auto it = settings.find(key);
    if (it == settings.end()) return static_cast<int>(record(key, fallback));
    char* end = nullptr;
    const long v = std::strtol(it->second.c_str(), &end, 10);
    if (it->second.empty() || *end != '\0' || v < -2147483647L || v > 2147483647L) bad(key, it->second, "an integer");
    return static_cast<int>(record(key, static_cast<double>(v)));
  }
  bool get_bool(const std::string& key, bool fallback) {
    const auto it = settings.find(key);
    bool v = fallback;
    if (it != settings.end()) {
      const std::string& s = it->second;
      if (s == "1" || s == "true" || s == "on" || s == "yes")
        v = true;
      else if (s == "0" || s == "false" || s == "off" || s == "no")
        v = false;
      else
        bad(key, s, "true or false");
    }
    resolved_[key] = v ? "true" : "false";
    return v;
  }
  std::string get_string(const std::string& key, const std::string& fallback) {
    const auto it = settings.find(key);
    const std::string v = it == settings.end() ? fallback : it->second;
    resolved_[key] = v;
    return v;
  }
  /// A value the method derived from its settings rather than read (e.g. "model_fingerprint", the model file's
  /// content): kept with the resolved options, so an evaluation with another file under the same path is not resumed.
  void record_derived(const std::string& key, const std::string& value) { resolved_[key] = value; }
  /// Every key a getter resolved, with its value as text.
  const std::map<std::string, std::string>& resolved() const { return resolved_; }
  /// Settings that no getter asked for.
  std::vector<std::string> unused() const {
    std::vector<std::string> out;
    for (const auto& [k, v] : settings)
      if (!resolved_.count(k)) out.push_back(k);
    return out;
  }

 private:
  double record(const std::string& key, double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    resolved_[key] = buf;
    return v;
  }
  [[noreturn]] static void bad(const std::string& key, const std::string& value, const char* expected) {
    throw Error("method option '" + key + "' must be " + expected + ", got '" + value + "'");
  }
  std::map<std::string, std::string> resolved_;
};

using MethodFactory = std::function<std::unique_ptr<RegistrationMethod>(MethodConfig&)>;

class MethodRegistry {
 public:
  /// Adds a method: `name` as --methods spells it, `label` as tables and legends show it. Throws on a duplicate.
  void add(const std::string& name, const std::string& label, MethodFactory factory) {
    if (name.empty() || name.find_first_of(",. \t") != std::string::npos)
      throw Error("method name '" + name + "' must be non-empty without commas, dots or spaces");
    if (entries_.count(name)) throw Error("method '" + name + "' is registered twice");
    entries_[name] = {label.empty() ? name : label, std::move(factory)};
    order_.push_back(name);
  }
  /// Replaces method `name`'s factory by `wrap` around it (a check after every estimate, say); methods composed
  /// from it before keep the original. Throws when unknown.
  void wrap(const std::string& name,
            const std::function<std::unique_ptr<RegistrationMethod>(std::unique_ptr<RegistrationMethod>,
                                                                    MethodConfig&)>& wrap) {
    MethodFactory inner = factory(name);
    entries_[name].factory = [inner, wrap](MethodConfig& c) { return wrap(inner(c), c); };
  }
  bool has(const std::string& name) const { return entries_.count(name) > 0; }
  /// Names in registration order.
  const std::vector<std::string>& names() const { return order_; }
  std::string label(const std::string& name) const { return has(name) ? entries_.at(name).label : name; }
  /// The factory of a registered method (to compose methods, e.g. a refinement around it); throws when unknown.
  const MethodFactory& factory(const std::string& name) const {
    if (!has(name)) throw Error("unknown method '" + name + "'");
    return entries_.at(name).factory;
  }

  /// Builds method `name`; throws Error naming the known methods when it is unknown, and naming the setting when
  /// `config` holds one the factory did not use (a typo would otherwise be silently ignored).
  std::unique_ptr<RegistrationMethod> create(const std::string& name, MethodConfig& config) const {
    const auto it = entries_.find(name);
    if (it == entries_.end()) {
      std::string known;
      for (const auto& n : order_) known += (known.empty() ? "" : ", ") + n;
      throw Error("unknown method '" + name + "' (this build has: " + known + ")");
    }
    auto method = it->second.factory(config);
    if (!method) throw Error("method '" + name + "': its factory returned nothing");
    const auto unused = config.unused();
    if (!unused.empty()) {
      std::string known;
      for (const auto& [k, v] : config.resolved()) known += (known.empty() ? "" : ", ") + k;
      throw Error("unknown option '" + name + "." + unused.front() + "' (" + name + " has: " + known + ")");
    }
    return method;
  }

 private:
  struct Entry {
    std::string label;
    MethodFactory factory;
  };
  std::map<std::string, Entry> entries_;
  std::vector<std::string> order_;
};

}  // namespace hdmnet
