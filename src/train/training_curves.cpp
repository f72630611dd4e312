#include "hdmnet/train/training_curves.h"

#include <algorithm>
#include <cmath>
#include <fstream>

#include "hdmnet/core/error.h"

#if HDMNET_HAVE_VIZ
#include "hdmnet/viz/plot.h"
#endif

namespace hdmnet::train {

void TrainingCurves::add_train(int64_t step, double loss) {
  train_step_.push_back(static_cast<double>(step));
  train_loss_.push_back(loss);
}

void TrainingCurves::add_val(int64_t step, double loss, double recall, double rte, double rre) {
  val_step_.push_back(static_cast<double>(step));
  val_loss_.push_back(loss);
  val_recall_.push_back(recall);
  val_rte_.push_back(rte);
  val_rre_.push_back(rre);
}

nlohmann::json TrainingCurves::to_json() const {
  // NaN is not JSON: store as null.
  auto arr = [](const std::vector<double>& v) {
    nlohmann::json a = nlohmann::json::array();
    for (double x : v) a.push_back(std::isfinite(x) ? nlohmann::json(x) : nlohmann::json());
    return a;
  };
  return {{"train_step", arr(train_step_)}, {"train_loss", arr(train_loss_)}, {"val_step", arr(val_step_)},
          {"val_loss", arr(val_loss_)},     {"val_recall", arr(val_recall_)}, {"val_rte", arr(val_rte_)},
          {"val_rre", arr(val_rre_)}};
}

TrainingCurves TrainingCurves::from_json(const nlohmann::json& j) {
  auto vec = [&](const char* key) {
    std::vector<double> v;
    for (const auto& x : j.at(key)) v.push_back(x.is_null() ? NAN : x.get<double>());
    return v;
  };
  TrainingCurves c;
  c.train_step_ = vec("train_step");
  c.train_loss_ = vec("train_loss");
  c.val_step_ = vec("val_step");
  c.val_loss_ = vec("val_loss");
  c.val_recall_ = vec("val_recall");
  c.val_rte_ = vec("val_rte");
  c.val_rre_ = vec("val_rre");
  return c;
}

BudgetCurve read_budget_curve(const std::string& log_path, const std::string& label) {
  std::ifstream in(log_path);
  if (!in) throw FileError(log_path, "cannot open the training log");
  BudgetCurve c;
  c.label = label;
  double offset_s = 0, last_s = 0;
  std::string line;
  for (std::size_t n = 1; std::getline(in, line); ++n) {
    if (line.empty()) continue;
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(line);
    } catch (const nlohmann::json::exception& e) {
      throw FileError(log_path, "line " + std::to_string(n) + " is not JSON: " + e.what());
    }
    if (!j.contains("elapsed_s") || !j["elapsed_s"].is_number()) continue;
    const double elapsed = j["elapsed_s"].get<double>();
    if (elapsed < last_s) offset_s += last_s;  // a new invocation (--resume) starts its clock at zero
    last_s = elapsed;
    if (j.value("type", "") != "val") continue;
    auto number = [&](const char* key) { return j.contains(key) && j[key].is_number() ? j[key].get<double>() : NAN; };
    c.hours.push_back((offset_s + elapsed) / 3600.0);
    c.step.push_back(number("step"));
    c.recall.push_back(number("recall"));
    c.rte_m.push_back(number("rte_mean_m"));
    c.rre_deg.push_back(number("rre_mean_deg"));
    c.loss.push_back(number("loss"));
    c.pairs.push_back(number("pairs"));
  }
  c.end_hours = (offset_s + last_s) / 3600.0;
  return c;
}

void chain_budget_curves(std::vector<BudgetCurve>& runs, double start_hours) {
  double start = start_hours;
  for (auto& r : runs) {
    for (double& h : r.hours) h += start;
    r.end_hours += start;
    start = r.end_hours;
  }
}

BudgetCurve validations_between(const BudgetCurve& run, double first_step, double last_step) {
  if (first_step <= 0 && !std::isfinite(last_step)) return run;  // the whole run
  BudgetCurve c;
  c.label = run.label;
  c.end_hours = run.end_hours;
  auto pick = [&](const std::vector<double>& from, std::vector<double>& to, std::size_t i) {
    if (i < from.size()) to.push_back(from[i]);
  };
  for (std::size_t i = 0; i < run.step.size(); ++i) {
    if (!(run.step[i] >= first_step && run.step[i] <= last_step)) continue;
    pick(run.hours, c.hours, i), pick(run.step, c.step, i), pick(run.recall, c.recall, i);
    pick(run.rte_m, c.rte_m, i), pick(run.rre_deg, c.rre_deg, i), pick(run.loss, c.loss, i);
    pick(run.pairs, c.pairs, i);
  }
  if (std::isfinite(last_step) && !c.hours.empty()) c.end_hours = c.hours.back();
  return c;
}

double LogTrend::at(double hours) const {
  const double v = intercept + slope_per_decade * std::log10(hours);
  return power_law ? std::pow(10.0, v) : v;
}

LogTrend fit_log_trend(const std::vector<double>& hours, const std::vector<double>& y, bool power_law) {
  if (hours.size() != y.size())
    throw Error("fit_log_trend: " + std::to_string(hours.size()) + " hours but " + std::to_string(y.size()) +
                " values");
  std::vector<double> u, v;
  for (std::size_t i = 0; i < hours.size(); ++i) {
    const bool usable = hours[i] > 0 && std::isfinite(hours[i]) && std::isfinite(y[i]) && (!power_law || y[i] > 0);
    if (usable) u.push_back(std::log10(hours[i])), v.push_back(power_law ? std::log10(y[i]) : y[i]);
  }
  if (u.size() < 3) throw Error("fit_log_trend: " + std::to_string(u.size()) + " usable points, 3 needed");
  const double n = static_cast<double>(u.size());
  double mu = 0, mv = 0;
  for (std::size_t i = 0; i < u.size(); ++i) mu += u[i] / n, mv += v[i] / n;
  double suu = 0, suv = 0;
  for (std::size_t i = 0; i < u.size(); ++i) suu += (u[i] - mu) * (u[i] - mu), suv += (u[i] - mu) * (v[i] - mv);
  if (!(suu > 0)) throw Error("fit_log_trend: every point has the same training time");
  LogTrend t;
  t.power_law = power_law;
  t.slope_per_decade = suv / suu;
  t.intercept = mv - t.slope_per_decade * mu;
  t.points = u.size();
  double ss = 0;
  for (std::size_t i = 0; i < u.size(); ++i) ss += std::pow(v[i] - (t.intercept + t.slope_per_decade * u[i]), 2);
  t.residual_sd = std::sqrt(ss / std::max(1.0, n - 2));  // two fitted parameters
  t.slope_se = t.residual_sd / std::sqrt(suu);
  return t;
}

std::vector<double> miss_rates(const BudgetCurve& run) {
  std::vector<double> m;
  for (std::size_t i = 0; i < run.recall.size(); ++i) {
    const double pairs = i < run.pairs.size() ? run.pairs[i] : NAN;
    m.push_back(std::isfinite(pairs) && pairs > 0 ? 1.0 - run.recall[i] + 0.5 / pairs : NAN);
  }
  return m;
}

#if !HDMNET_HAVE_VIZ
void TrainingCurves::write_png(const std::string&) const {}  // built without Cairo: the curves stay in the log
void write_budget_png(const std::string& path, const std::vector<BudgetCurve>&, const TrendLine*) {
  throw FileError(path, "this build has no plotting (Cairo)");
}
#else
void write_budget_png(const std::string& path, const std::vector<BudgetCurve>& runs, const TrendLine* trend) {
  using namespace hdmnet::viz;
  Plot recall, rte;
  recall.title = "validation recall (RTE < 2 m, RRE < 5 deg)";
  rte.title = "validation RTE of successful pairs";
  recall.x.label = rte.x.label = "training hours";
  recall.y.label = "recall %";
  recall.y.min = 0;
  recall.y.max = 1;
  recall.y.tick_label_scale = 100;
  rte.y.label = "RTE (m)";
  rte.y.min = 0;
  recall.legend = LegendPosition::kBottomRight;
  rte.legend = LegendPosition::kTopRight;
  for (const auto& r : runs) {
    recall.series.push_back({r.label, r.hours, r.recall});
    rte.series.push_back({r.label, r.hours, r.rte_m});
  }
  if (trend) {
    // The fitted lines are straight on a log10(hours) axis; sampled densely so that they stay straight there.
    Series fr{trend->label, {}, {}}, ft{trend->label, {}, {}};
    const int n = 32;
    for (int i = 0; i <= n; ++i) {
      const double h = trend->from_hours * std::pow(trend->to_hours / trend->from_hours, double(i) / n);
      if (trend->miss_rate) {
        fr.x.push_back(h);
        fr.y.push_back(std::clamp(1.0 - (trend->miss_rate->at(h) - trend->miss_offset), 0.0, 1.0));
      }
      if (trend->rte_m) {
        ft.x.push_back(h);
        ft.y.push_back(std::max(0.0, trend->rte_m->at(h)));
      }
    }
    fr.dashed = ft.dashed = true;
    fr.color = ft.color = Color{0, 0, 0, 0.8};
    if (!fr.x.empty()) recall.series.push_back(fr);
    if (!ft.x.empty()) rte.series.push_back(ft);
    recall.x.log_scale = rte.x.log_scale = true;
    recall.x.label = rte.x.label = "training hours (log scale)";
  }
  ImageOptions io;
  io.width_px = 640;
  io.height_px = 420;
  write_png_grid(path, {recall, rte}, 2, io);
}

void TrainingCurves::write_png(const std::string& path) const {
  using namespace hdmnet::viz;
  Plot loss;
  loss.title = "loss";
  loss.x.label = "step";
  loss.y.label = "loss";
  loss.y.log_scale = true;
  loss.legend = LegendPosition::kTopRight;
  loss.series.push_back({"train", train_step_, train_loss_});
  Series val{"validation", val_step_, val_loss_};
  val.style = val_step_.size() < 2 ? SeriesStyle::kPoints : SeriesStyle::kLine;
  val.point_radius_px = 4;
  loss.series.push_back(val);

  Plot recall;
  recall.title = "validation recall (RTE < 2 m, RRE < 5 deg)";
  recall.x.label = "step";
  recall.y.label = "recall %";
  recall.y.min = 0;
  recall.y.max = 1;
  recall.y.tick_label_scale = 100;
  recall.legend = LegendPosition::kNone;
  Series r{"recall", val_step_, val_recall_};
  r.style = val.style;
  r.point_radius_px = 4;
  recall.series.push_back(r);

  Plot errors;
  errors.title = "validation errors of successful pairs";
  errors.x.label = "step";
  errors.y.label = "RTE m / RRE deg";
  errors.legend = LegendPosition::kTopRight;
  Series rte{"RTE (m)", val_step_, val_rte_}, rre{"RRE (deg)", val_step_, val_rre_};
  rte.style = rre.style = val.style;
  rte.point_radius_px = rre.point_radius_px = 4;
  errors.series = {rte, rre};

  // A log axis needs positive values: drop the series entries that are not (e.g. an empty validation).
  for (auto& s : loss.series) {
    Series kept{s.label, {}, {}, s.style};
    kept.point_radius_px = s.point_radius_px;
    for (std::size_t i = 0; i < s.x.size(); ++i)
      if (std::isfinite(s.y[i]) && s.y[i] > 0) kept.x.push_back(s.x[i]), kept.y.push_back(s.y[i]);
    s = kept;
  }
  ImageOptions io;
  io.width_px = 640;
  io.height_px = 420;
  write_png_grid(path, {loss, recall, errors}, 3, io);
}
#endif

}  // namespace hdmnet::train
