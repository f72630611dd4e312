// hdmnet convert IN OUT [--voxel M] [--sample N]: change format, optionally voxelise and sample
// (docs/reference/data_formats.md "Scans").
#include <cstdio>

#include "commands.h"
#include "hdmnet/core/error.h"
#include "hdmnet/geometry/preprocess.h"
#include "hdmnet/io/io.h"

namespace hdmnet::cli {

namespace {
io::PcdEncoding parse_pcd_encoding(const std::string& s) {
  if (s == "ascii") return io::PcdEncoding::kAscii;
  if (s == "binary") return io::PcdEncoding::kBinary;
  if (s == "binary_compressed") return io::PcdEncoding::kBinaryCompressed;
  throw Error("unknown PCD encoding '" + s + "' (expected ascii, binary or binary_compressed)");
}
io::PlyEncoding parse_ply_encoding(const std::string& s) {
  if (s == "ascii") return io::PlyEncoding::kAscii;
  if (s == "binary" || s == "binary_little_endian") return io::PlyEncoding::kBinaryLittleEndian;
  if (s == "binary_big_endian") return io::PlyEncoding::kBinaryBigEndian;
  throw Error("unknown PLY encoding '" + s + "' (expected ascii, binary_little_endian or binary_big_endian)");
}
}  // namespace

Command add_convert_command(CLI::App& app) {
  struct Args {
    std::string in, out;
    std::string in_format = "auto", out_format = "auto";
    double voxel_m = 0.0;
    std::string voxel_mode = "first";
    std::size_t sample = 0;
    uint64_t seed = 0;
    bool drop_non_finite = false;
    std::string pcd_encoding = "binary", ply_encoding = "binary_little_endian";
  };
  auto a = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand("convert", "Convert a scan between formats, optionally voxelised and sampled");
  sub->add_option("IN", a->in, "Input scan")->required();
  sub->add_option("OUT", a->out, "Output scan (written atomically; format from the extension)")->required();
  sub->add_option("--in-format", a->in_format, "auto, kitti, nuscenes, pcd, ply")->capture_default_str();
  sub->add_option("--out-format", a->out_format, "auto, kitti, nuscenes, pcd, ply")->capture_default_str();
  sub->add_option("--voxel", a->voxel_m, "Voxel size in metres (0 = none; the paper uses 0.3)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--voxel-mode", a->voxel_mode, "first (keep one original point per voxel) or centroid")
      ->capture_default_str();
  sub->add_option("--sample", a->sample, "Random sample to exactly N points, padding by duplicates (0 = none)");
  sub->add_option("--seed", a->seed, "Seed of the random sampling")->capture_default_str();
  sub->add_flag("--drop-non-finite", a->drop_non_finite, "Drop NaN / inf points instead of failing");
  sub->add_option("--pcd-encoding", a->pcd_encoding, "ascii, binary, binary_compressed")->capture_default_str();
  sub->add_option("--ply-encoding", a->ply_encoding, "ascii, binary_little_endian, binary_big_endian")
      ->capture_default_str();

  return {sub, [a] {
            io::ReadOptions ro;
            ro.format = io::parse_cloud_format(a->in_format);
            ro.non_finite = a->drop_non_finite ? io::NonFinitePolicy::kDrop : io::NonFinitePolicy::kError;
            io::WriteOptions wo;
            wo.format = io::parse_cloud_format(a->out_format);
            wo.pcd_encoding = parse_pcd_encoding(a->pcd_encoding);
            wo.ply_encoding = parse_ply_encoding(a->ply_encoding);
            geometry::PreprocessOptions po;
            po.voxel_size_m = a->voxel_m;
            po.voxel_mode = geometry::parse_voxel_mode(a->voxel_mode);
            po.num_points = a->sample;
            po.seed = a->seed;

            const PointCloud in = io::read_point_cloud(a->in, ro);
            PointCloud out;
            try {
              out = preprocess(in, po);
            } catch (const Error& e) {
              throw FileError(a->in, e.what());
            }
            io::write_point_cloud(a->out, out, wo);
            std::printf("%s: %zu points -> %s: %zu points\n", a->in.c_str(), in.size(), a->out.c_str(), out.size());
            return 0;
          }};
}

}  // namespace hdmnet::cli
