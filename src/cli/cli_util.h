// Helpers shared by the subcommands.
#pragma once

#include <optional>
#include <string>

namespace hdmnet::cli {

/// The project's shared/ folder: $HDMNET_SHARED_DIR, else ../shared from the working directory, else the one
/// beside the checkout the binary was built in. Empty when none holds data/kitti00.
std::string find_shared_dir();

/// Seconds since an arbitrary epoch (steady clock).
double now_s();

}  // namespace hdmnet::cli
