// Checkpoints: weights together with their options and a format version, in a torch archive.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "hdmnet/model/hdmnet.h"

namespace hdmnet::model {

constexpr int kCheckpointFormatVersion = 1;

struct CheckpointInfo {
  HDMNetOptions options;
  nlohmann::json metadata = nlohmann::json::object();  ///< e.g. {"trained": true, "step": 12000, "stage": "full"}
  bool trained() const { return metadata.value("trained", false); }
};

/// Writes atomically (temporary file, then rename). Extra archives (optimizer state, ...) can be added by the
/// trainer through `extra`, called with the archive before it is written.
void save_checkpoint(const std::string& path, HDMNet& model, const nlohmann::json& metadata,
                     const std::function<void(torch::serialize::OutputArchive&)>& extra = nullptr);

/// Reads the options and metadata only.
CheckpointInfo read_checkpoint_info(const std::string& path);

/// Loads weights into a new model built from the checkpoint's options, on `device`. When `expected` is given and
/// differs, throws hdmnet::FileError listing which options differ.
HDMNet load_checkpoint(const std::string& path, const torch::Device& device, CheckpointInfo* info = nullptr,
                       const HDMNetOptions* expected = nullptr,
                       const std::function<void(torch::serialize::InputArchive&)>& extra = nullptr);

}  // namespace hdmnet::model
