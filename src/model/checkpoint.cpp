#include "hdmnet/model/checkpoint.h"

#include <filesystem>
#include <sstream>

#include "hdmnet/core/error.h"
#include "hdmnet/io/atomic_file.h"
#include "pickle_check.h"

namespace hdmnet::model {

void save_checkpoint(const std::string& path, HDMNet& model, const nlohmann::json& metadata,
                     const std::function<void(torch::serialize::OutputArchive&)>& extra) {
  torch::serialize::OutputArchive archive;
  archive.write("format_version", c10::IValue(static_cast<int64_t>(kCheckpointFormatVersion)));
  archive.write("options", c10::IValue(model->options().to_json().dump()));
  archive.write("metadata", c10::IValue(metadata.dump()));
  torch::serialize::OutputArchive weights;
  model->save(weights);
  archive.write("model", weights);
  if (extra) extra(archive);
  // Serialised in memory first: LibTorch's writer, given a file stream that fails (a full disk), aborts the process
  // from a destructor. The bytes then go out through AtomicFile, which reports the failure naming the file and
  // leaves the previous checkpoint in place.
  std::ostringstream bytes;
  archive.save_to(bytes);
  io::AtomicFile file(path);
  const std::string& b = bytes.str();
  file.stream().write(b.data(), static_cast<std::streamsize>(b.size()));
  file.commit();
}

namespace {
// LibTorch's readers throw c10::Error, but also torch::jit::ErrorReport and others that are not c10::Errors (a
// damaged archive's TorchScript type names: found by fuzz_checkpoint): every one becomes a FileError naming the file.
template <class F>
auto torch_reading(const std::string& path, const char* what, F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const Error&) {
    throw;
  } catch (const c10::Error& e) {
    throw FileError(path, std::string(what) + ": " + e.what_without_backtrace());
  } catch (const std::exception& e) {
    // TorchScript reports start with a line break and run over many lines: keep their first line.
    std::string why = e.what();
    const auto begin = why.find_first_not_of("\n ");
    why = begin == std::string::npos ? std::string() : why.substr(begin);
    why = why.substr(0, why.find('\n'));
    throw FileError(path, std::string(what) + ": " + why);
  }
}

torch::serialize::InputArchive open_archive(const std::string& path) {
  if (!std::filesystem::exists(path)) throw FileError(path, "no such file");
  torch::serialize::InputArchive archive;
  torch_reading(path, "not an hdmnet checkpoint (torch archive could not be read)", [&] {
    // Checked before LibTorch's zip reader and unpickler, which trust what they read; loaded from the same bytes.
    std::istringstream in(detail::read_checked_archive(path));
    archive.load_from(in);
  });
  return archive;
}

CheckpointInfo read_info(torch::serialize::InputArchive& archive, const std::string& path) {
  c10::IValue version, options, metadata;
  auto try_read = [&](const char* key, c10::IValue& v) {
    return torch_reading(path, "checkpoint damaged", [&] { return archive.try_read(key, v); });
  };
  if (!try_read("format_version", version) || !version.isInt())
    throw FileError(path, "not an hdmnet checkpoint (no format_version)");
  if (version.toInt() != kCheckpointFormatVersion)
    throw FileError(path, "checkpoint format version " + std::to_string(version.toInt()) + ", this build reads " +
                              std::to_string(kCheckpointFormatVersion));
  if (!try_read("options", options) || !options.isString()) throw FileError(path, "checkpoint has no options");
  CheckpointInfo info;
  try {
    info.options = HDMNetOptions::from_json(nlohmann::json::parse(options.toStringRef()));
    if (try_read("metadata", metadata) && metadata.isString())
      info.metadata = nlohmann::json::parse(metadata.toStringRef());
  } catch (const std::exception& e) {
    throw FileError(path, std::string("checkpoint options unreadable: ") + e.what());
  }
  return info;
}
}  // namespace

CheckpointInfo read_checkpoint_info(const std::string& path) {
  auto archive = open_archive(path);
  return read_info(archive, path);
}

HDMNet load_checkpoint(const std::string& path, const torch::Device& device, CheckpointInfo* info_out,
                       const HDMNetOptions* expected,
                       const std::function<void(torch::serialize::InputArchive&)>& extra) {
  auto archive = open_archive(path);
  const CheckpointInfo info = read_info(archive, path);
  if (expected) {
    const auto diff = expected->differences(info.options);
    if (!diff.empty()) {
      std::string msg = "checkpoint was trained with other options (expected vs checkpoint):";
      for (const auto& d : diff) msg += "\n  " + d;
      throw FileError(path, msg);
    }
  }
  HDMNet model(info.options);
  torch::serialize::InputArchive weights;
  if (!torch_reading(path, "checkpoint damaged", [&] { return archive.try_read("model", weights); }))
    throw FileError(path, "checkpoint has no weights");
  torch_reading(path, "weights do not fit the checkpoint's options", [&] { model->load(weights); });
  if (extra) torch_reading(path, "checkpoint damaged", [&] { extra(archive); });
  model->to(device);
  if (info_out) *info_out = info;
  return model;
}

}  // namespace hdmnet::model
