// Reading and writing scans: KITTI .bin, nuScenes .pcd.bin, PCD (ascii / binary / binary_compressed), PLY
// (ascii / binary little- and big-endian). Format by extension unless given.
#pragma once

#include <string>

#include "hdmnet/geometry/point_cloud.h"

namespace hdmnet::io {

enum class CloudFormat {
  kAuto,         ///< from the file name: .pcd.bin -> nuScenes, .bin -> KITTI, .pcd, .ply
  kKittiBin,     ///< 4 float32 per point: x y z reflectance (16 B)
  kNuscenesBin,  ///< 5 float32 per point: x y z intensity ring (20 B)
  kPcd,
  kPly,
};

/// "kitti" / "bin", "nuscenes" / "pcd.bin", "pcd", "ply", "auto"; throws hdmnet::Error on anything else.
CloudFormat parse_cloud_format(const std::string& name);
const char* cloud_format_name(CloudFormat format);
/// The format of `path` by its extension; throws hdmnet::Error naming the path when it is not recognised.
CloudFormat format_from_path(const std::string& path);

/// What to do with points whose coordinates are NaN or infinite.
enum class NonFinitePolicy {
  kError,  ///< throw a FileError naming the file and the first such point (the default)
  kDrop,   ///< silently drop them
  kKeep,   ///< keep them (for inspection, e.g. `hdmnet info`)
};

struct ReadOptions {
  CloudFormat format = CloudFormat::kAuto;
  NonFinitePolicy non_finite = NonFinitePolicy::kError;
  bool allow_empty = false;  ///< an empty cloud is an error unless this is set
};

/// Reads a scan. Throws hdmnet::FileError (naming the file and the problem) on a missing or unreadable file, a
/// size that is not a multiple of the record size, a malformed header, non-finite coordinates (per policy) or
/// an empty cloud.
PointCloud read_point_cloud(const std::string& path, const ReadOptions& options = {});

enum class PcdEncoding { kAscii, kBinary, kBinaryCompressed };
enum class PlyEncoding { kAscii, kBinaryLittleEndian, kBinaryBigEndian };

struct WriteOptions {
  CloudFormat format = CloudFormat::kAuto;
  PcdEncoding pcd_encoding = PcdEncoding::kBinary;
  PlyEncoding ply_encoding = PlyEncoding::kBinaryLittleEndian;
};

/// Writes a scan atomically (a temporary file in the same folder, then rename): a failed write never leaves a
/// half-written file nor touches an existing one. Missing intensity is written as 0, missing ring as 0 for the
/// fixed-record formats. Throws hdmnet::FileError on failure.
void write_point_cloud(const std::string& path, const PointCloud& cloud, const WriteOptions& options = {});

}  // namespace hdmnet::io
