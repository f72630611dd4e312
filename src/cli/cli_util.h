// Helpers shared by the subcommands.
#pragma once

#include <optional>
#include <string>

namespace hdmnet::cli {

/// The project's shared/ folder: $HDMNET_SHARED_DIR, else ../shared from the working directory, else the one
/// beside the checkout the binary was built in. Empty when none holds data/kitti00.
std::string find_shared_dir();

/// The checkpoint a command uses: `given` when not empty; else $HDMNET_MODEL; else the shipped model beside the
/// binary (build/bin/hdmnet -> models/hdmnet_kitti.pt of the checkout; PREFIX/bin/hdmnet ->
/// PREFIX/share/hdmnet/models/hdmnet_kitti.pt when installed). Empty when none is there (the network then runs with
/// random weights and says so).
std::string resolve_model(const std::string& given);
/// The shipped model for a sensor (`--sensor`: a profile name, or kitti / nuscenes), found as resolve_model finds
/// the shipped one; Error naming the shipped models when there is none for it.
std::string resolve_sensor_model(const std::string& sensor);

}  // namespace hdmnet::cli
