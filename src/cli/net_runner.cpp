#include "net_runner.h"

#include <chrono>

#include "hdmnet/model/hdmnet_registration.h"
#include "hdmnet/model/runtime.h"

namespace hdmnet::cli {

struct NetRunner::Impl {
  explicit Impl(const model::HDMNetRegistrationOptions& options) : net(options) {}
  model::HDMNetRegistration net;
};

NetRunner::NetRunner(const std::string& model_path, uint64_t seed, int threads) {
  model::configure_runtime(threads);
  const auto t0 = std::chrono::steady_clock::now();
  impl_ = std::make_unique<Impl>(model::HDMNetRegistrationOptions{model_path, "cpu", seed});
  load_ms_ = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

NetRunner::~NetRunner() = default;

bool NetRunner::trained() const { return impl_->net.trained(); }
std::string NetRunner::describe() const { return impl_->net.describe(); }

RegistrationDetails NetRunner::register_scans(const PointCloud& source, const PointCloud& target) {
  return impl_->net.register_scans_detailed(source, target);
}

}  // namespace hdmnet::cli
