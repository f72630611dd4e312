// hdmnet info FILE: format, point count, attributes, bounds and NaN count of a scan.
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "hdmnet/io/io.h"

namespace hdmnet::cli {

Command add_info_command(CLI::App& app) {
  struct Args {
    std::string path;
    std::string format = "auto";
    bool json = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand("info", "Summarise a scan: format, points, attributes, bounds, non-finite count");
  sub->add_option("FILE", args->path, "Scan (.bin KITTI, .pcd.bin nuScenes, .pcd, .ply)")->required();
  sub->add_option("--format", args->format, "Override the format: auto, kitti, nuscenes, pcd, ply")
      ->capture_default_str();
  sub->add_flag("--json", args->json, "Print one JSON object instead of text");

  return {
      sub, [args] {
        io::ReadOptions options;
        options.format = io::parse_cloud_format(args->format);
        options.non_finite = io::NonFinitePolicy::kKeep;  // count them rather than fail
        options.allow_empty = true;
        const io::CloudFormat format =
            options.format == io::CloudFormat::kAuto ? io::format_from_path(args->path) : options.format;
        const PointCloud cloud = io::read_point_cloud(args->path, options);
        const std::size_t non_finite = count_non_finite(cloud);
        const geometry::Bounds b = compute_bounds(cloud);
        const bool has_bounds = cloud.size() > non_finite;
        if (args->json) {
          nlohmann::json j = {
              {"file", args->path},       {"format", io::cloud_format_name(format)}, {"points", cloud.size()},
              {"non_finite", non_finite}, {"has_intensity", cloud.has_intensity()},  {"has_ring", cloud.has_ring()}};
          if (has_bounds) {
            j["bounds_min_m"] = {b.min.x(), b.min.y(), b.min.z()};
            j["bounds_max_m"] = {b.max.x(), b.max.y(), b.max.z()};
          }
          std::cout << j.dump(2) << "\n";
          return 0;
        }
        std::printf("file:        %s\n", args->path.c_str());
        std::printf("format:      %s\n", io::cloud_format_name(format));
        std::printf("points:      %zu\n", cloud.size());
        std::printf("non-finite:  %zu\n", non_finite);
        std::printf("attributes:  xyz%s%s\n", cloud.has_intensity() ? " intensity" : "",
                    cloud.has_ring() ? " ring" : "");
        if (has_bounds) {
          std::printf("bounds min:  %.3f %.3f %.3f m\n", b.min.x(), b.min.y(), b.min.z());
          std::printf("bounds max:  %.3f %.3f %.3f m\n", b.max.x(), b.max.y(), b.max.z());
        }
        return 0;
      }};
}

}  // namespace hdmnet::cli
