// The trainer's checkpoints and its log. (Trainer::State, src/train/trainer_state.h)
#include "trainer_state.h"

namespace hdmnet::train {

namespace fs = std::filesystem;

namespace trainer_detail {

void cut_partial_last_line(const std::string& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) return;
  std::streamoff end = in.tellg(), keep = end;
  char c = '\n';
  while (keep > 0) {
    in.seekg(keep - 1);
    in.get(c);
    if (c == '\n') break;
    --keep;
  }
  if (keep == end) return;
  std::error_code ec;
  fs::resize_file(path, static_cast<std::uintmax_t>(keep), ec);
  if (ec) throw FileError(path, "cannot cut off a partial last line: " + ec.message());
}

}  // namespace trainer_detail

using namespace trainer_detail;

void Trainer::State::log_line(const nlohmann::json& j) {
  if (!is_root) return;
  log << j.dump() << "\n";
  log.flush();
  // A line that did not reach the file (a full disk) stops the run rather than leave a gap in its log.
  if (!log) throw FileError((std::filesystem::path(o.out_dir) / "train_log.jsonl").string(), "cannot append a line");
}

std::string Trainer::State::sensor_axes() const {
  if (!o.sensor_mounting.empty() || o.train_data.format != DatasetFormat::kNuscenes) return "kitti";
  return "nuscenes";
}

void Trainer::State::save(const std::string& name) {
  if (!is_root) return;
  nlohmann::json state = {{"epoch", epoch},
                          {"position", position},
                          {"step", step},
                          {"best_val_loss", best_val_loss},
                          {"selection", selection()},
                          {"stage", stage_name(o.stage)},
                          {"sensor_mounting", o.sensor_mounting},
                          {"world_size", dist ? dist->world_size() : 1}};
  nlohmann::json meta = {{"trained", true},
                         {"stage", stage_name(o.stage)},
                         {"step", step},
                         {"epoch", epoch},
                         {"train_data", o.train_data.root},
                         {"seed", o.seed},
                         // The axes of the training scans: what HDMNetRegistration turns other scans into.
                         {"sensor_axes", sensor_axes()}};
  model::save_checkpoint((fs::path(o.out_dir) / name).string(), net, meta, [&](torch::serialize::OutputArchive& a) {
    torch::serialize::OutputArchive opt;
    optimizer->save(opt);
    a.write("optimizer", opt);
    a.write("train_state", c10::IValue(state.dump()));
    a.write("curves", c10::IValue(curves.to_json().dump()));
  });
}

nlohmann::json Trainer::State::selection() const {
  nlohmann::json j = {{"val_min_gap", val_short_loader ? o.val_min_gap : 0},
                      {"val_weight", val_weight},
                      {"val_sequences", o.val_data.sequences},
                      {"max_val_pairs", o.max_val_pairs},
                      {"val_both_directions", o.val_both_directions}};
  if (o.coarse_position_weight > 0) j["coarse_position_weight"] = o.coarse_position_weight;
  if (o.coarse_confidence_weight > 0) j["coarse_confidence_weight"] = o.coarse_confidence_weight;
  return j;
}

}  // namespace hdmnet::train
