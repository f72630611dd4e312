// The methods tests' scans: simulated KITTI-layout pairs of an urban sequence (08, default seed), read into memory.
#pragma once

#include <vector>

#include "hdmnet/eval/evaluate.h"
#include "hdmnet/io/io.h"
#include "hdmnet/sim/simulate.h"
#include "test_util.h"

namespace hdmnet::test {

struct SimulatedPair {
  PointCloud source, target;
  Transform T_target_source;
};

/// Pairs i -> i + 10 (about 10 m apart) at `indices`, from a sequence of `frames` frames.
inline std::vector<SimulatedPair> simulated_urban_pairs(int frames, const std::vector<std::size_t>& indices) {
  const TempDir dir;
  sim::SimulateOptions o;
  o.out_dir = dir.path().string();
  o.sequences = {8};
  o.frames = frames;
  o.scene = "urban";
  sim::simulate_dataset(o);
  DatasetOptions d;
  d.root = o.out_dir;
  d.sequences = "08";
  d.gap = 10;
  const std::vector<ScanPair> pairs = load_eval_pairs(d);
  std::vector<SimulatedPair> out;
  for (std::size_t i : indices)
    out.push_back({io::read_point_cloud(pairs.at(i).source_path), io::read_point_cloud(pairs.at(i).target_path),
                   pairs.at(i).T_target_source});
  return out;
}

}  // namespace hdmnet::test
