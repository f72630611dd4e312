// A single rigid transform in a text file: the --gt argument of `hdmnet visualize` and `hdmnet demo`.
#pragma once

#include <string>

#include "hdmnet/geometry/transform.h"

namespace hdmnet::io {

/// Reads T_target_source from a text file of whitespace-separated numbers (any line breaks; '#' starts a comment
/// to the end of the line): 16 numbers = a 4x4 matrix, 12 = a 3x4 row-major [R | t] (a KITTI pose line, or the
/// matrix part of an HRegNet pair-list line). The rotation must be orthonormal within 1e-4 (it is then
/// re-orthonormalised: files hold few decimals). Throws FileError naming the file on a missing file, a token that
/// is not a number, another count, or a matrix that is not rigid.
Transform read_transform_file(const std::string& path);

/// Writes `T_target_source` as read_transform_file reads it: a '#' comment line (`comment`, when not empty), then
/// the 3x4 row-major [R | t] on three lines with 9 decimals. Atomic: the file is whole or untouched.
void write_transform_file(const std::string& path, const Transform& T_target_source, const std::string& comment = "");

}  // namespace hdmnet::io
