// Helpers shared by the subcommands.
#pragma once

#include <optional>
#include <string>

namespace CLI {
class App;
}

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

/// A library message as a command-line user reads it. The library names the options of a call by their fields in
/// backquotes (`out_dir`, `overwrite`); each one that `command` has as a flag becomes the flag (--out,
/// --overwrite): --NAME with dashes for underscores, or the flag of the few fields named otherwise. Other
/// backquoted text stays as it is.
std::string with_flags(const std::string& message, const CLI::App& command);

}  // namespace hdmnet::cli
