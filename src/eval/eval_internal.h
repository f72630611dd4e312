// Internal to hdmnet_eval: what the run (run_evaluation.cpp) shares with merging and comparing (evaluate.cpp), the
// output folder's files and its options.json.
#pragma once

#include <initializer_list>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "hdmnet/data/dataset.h"
#include "hdmnet/eval/evaluate.h"
#include "hdmnet/geometry/preprocess.h"

namespace hdmnet::eval_detail {

using json = nlohmann::ordered_json;

/// The files of an output folder (--overwrite removes them).
extern const char* const kOutputs[7];

/// The pair spacing a dataset's options resolve to (the data library's default when not given).
int resolved_gap(const DatasetOptions& o);
const char* voxel_mode_name(geometry::VoxelMode m);

/// summary.json, table.md (also returned in `table`) and the recall plots.
void write_reports(const std::string& out_dir, const std::vector<MethodSummary>& summaries, const json& options,
                   std::size_t pairs, bool complete, const RecallCurveOptions& curves, const RecallPlotOptions& plots,
                   std::string& table);

/// A JSON file; FileError naming it when absent or not JSON.
json read_json(const std::string& path);
json without(json j, std::initializer_list<const char*> keys);
/// The first key where two option objects differ, for an error message; empty when they agree.
std::string first_difference(const json& a, const json& b, const std::string& prefix = "");
/// The methods' labels as the options name them.
std::vector<std::string> labels_of(const json& options, const std::vector<std::string>& methods);

}  // namespace hdmnet::eval_detail
