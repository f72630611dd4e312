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

std::string Trainer::State::scan_mounting() const {
  if (!o.sensor_mounting.empty()) return o.sensor_mounting;
  return o.train_data.format == DatasetFormat::kNuscenes ? "nuscenes" : "kitti";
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
                         {"sensor_axes", sensor_axes()},
                         {"sensor_mounting", scan_mounting()}};
  if (!training_sensor.is_null()) meta["sensor"] = training_sensor;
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

void Trainer::State::resume_from(const std::string& last, torch::serialize::InputArchive& optimizer_state,
                                 nlohmann::json& resumed_selection) {
  std::optional<std::string> resumed_mounting;  // absent in runs from before the option: not checked
  net = model::load_checkpoint(last, device, nullptr, nullptr, [&](torch::serialize::InputArchive& a) {
    c10::IValue state, curves_value;
    if (!a.try_read("train_state", state)) throw FileError(last, "not a training checkpoint (no train_state)");
    const auto j = nlohmann::json::parse(state.toStringRef());
    if (j.at("stage") != stage_name(o.stage))
      throw FileError(last, std::string("checkpoint is of stage ") + j.at("stage").get<std::string>() +
                                ", this run is stage " + stage_name(o.stage));
    epoch = j.at("epoch");
    position = j.at("position");
    step = j.at("step");
    if (j.contains("sensor_mounting")) resumed_mounting = j.at("sensor_mounting").get<std::string>();
    // JSON has no infinity: "no validation yet" is stored as null.
    best_val_loss =
        j.at("best_val_loss").is_null() ? std::numeric_limits<double>::infinity() : j.at("best_val_loss").get<double>();
    // Runs from before val_min_gap validated at their one spacing.
    resumed_selection =
        j.contains("selection") ? j.at("selection") : nlohmann::json{{"val_min_gap", 0}, {"val_weight", 1.0}};
    if (a.try_read("curves", curves_value))
      curves = TrainingCurves::from_json(nlohmann::json::parse(curves_value.toStringRef()));
    a.read("optimizer", optimizer_state);
  });
  const std::string conflict = o.architecture.first_conflict(net->options());
  if (!conflict.empty())
    throw FileError(last, "`resume`: the run was trained with `" + conflict + "` otherwise; drop the switch");
  // Resuming with another mounting would train on differently turned scans without a word.
  if (resumed_mounting && *resumed_mounting != o.sensor_mounting)
    throw FileError(last, "`resume`: the run was trained with `sensor_mounting` '" + *resumed_mounting +
                              "', this command gives '" + o.sensor_mounting + "'");
}

void Trainer::State::check_resumed_options() const {
  const fs::path dir(o.out_dir);
  nlohmann::json run;  // the options the run last went on with
  std::string source = (dir / "train_log.jsonl").string();
  std::ifstream log(source);
  for (std::string line; std::getline(log, line);) {
    if (line.find("\"type\":\"resume\"") == std::string::npos) continue;
    const auto j = nlohmann::json::parse(line, nullptr, /*allow_exceptions=*/false);
    if (j.is_object() && j.value("type", "") == "resume" && j.contains("options")) run = j.at("options");
  }
  if (run.is_null()) {
    source = (dir / "options.json").string();
    std::ifstream in(source);
    if (!in) return;  // a run from before options.json: nothing to compare with
    run = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
    if (!run.is_object()) throw FileError(source, "not a JSON object");
  }
  const nlohmann::json now = o.to_json();
  for (const std::string& key : options_kept_on_resume()) {
    if (!run.contains(key) || !now.contains(key) || run.at(key) == now.at(key)) continue;
    throw FileError(source, "`resume`: the run was trained with `" + key + "` " + run.at(key).dump() +
                                ", this command gives " + now.at(key).dump() +
                                ": give the same, or start a new run from its last.pt with `init`");
  }
}

void Trainer::State::init_weights() {
  if (!o.init_checkpoint.empty()) {
    net = model::load_checkpoint(o.init_checkpoint, device);
    if (!o.architecture.first_conflict(net->options()).empty()) {
      model::HDMNetOptions m = net->options();
      o.architecture.apply(m);
      std::vector<std::string> fresh;
      net = model::with_architecture(net, m, &fresh);
      if (is_root)
        std::printf("init: %s with the switches given; %zu weights start fresh (%s%s)\n", o.init_checkpoint.c_str(),
                    fresh.size(), fresh.empty() ? "" : fresh.front().c_str(), fresh.size() > 1 ? ", ..." : "");
    }
  } else {
    o.architecture.apply(o.model);
    net = HDMNet(o.model);
    net->to(device);
  }
  if (!o.resume && (o.num_points > 0 || !o.keypoints.empty())) {  // a resumed run keeps its own sizes
    model::HDMNetOptions m = net->options();
    if (o.num_points > 0) m.num_points = o.num_points;
    if (!o.keypoints.empty()) {
      if (o.keypoints.size() != 3) throw Error("train: `keypoints` takes three numbers (layers 1, 2, 3)");
      for (std::size_t l = 0; l < 3; ++l) m.layers[l].num_keypoints = o.keypoints[l];
    }
    net = model::with_sampling(net, m);  // validates m
  }
}

void Trainer::State::open_run() {
  fs::create_directories(o.out_dir);
  // options.json describes the run as it was started (its init checkpoint, its sizes): a resumed run keeps it and
  // logs the resuming command's options instead, which leave those empty.
  const std::string options_path = (fs::path(o.out_dir) / "options.json").string();
  const bool keep_options = o.resume && fs::exists(options_path);
  if (!keep_options) io::write_file_atomically(options_path, o.to_json().dump(2) + "\n");
  const std::string log_path = (fs::path(o.out_dir) / "train_log.jsonl").string();
  cut_partial_last_line(log_path);  // an interrupted write's remains: the next line starts on a line of its own
  log.open(log_path, std::ios::app);
  if (!log) throw FileError((fs::path(o.out_dir) / "train_log.jsonl").string(), "cannot open for appending");
  if (keep_options) log_line({{"type", "resume"}, {"step", step}, {"options", o.to_json()}});
  if (!selection_changed_from.is_null()) {
    log_line({{"type", "selection_changed"},
              {"step", step},
              {"from", selection_changed_from},
              {"to", selection()},
              {"requested", o.choose_best_afresh}});
    if (selection_changed_from != selection())
      std::printf("resume: the validation differs from the run's (%s, now %s): best.pt is chosen afresh\n",
                  selection_changed_from.dump().c_str(), selection().dump().c_str());
    if (o.choose_best_afresh) std::printf("resume: best.pt is chosen afresh, as asked (--choose-best-afresh)\n");
  }
}

}  // namespace hdmnet::train
