#include "hdmnet/eval/records.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <numeric>
#include <set>
#include <sstream>

#include "hdmnet/core/error.h"
#include "hdmnet/viz/plot.h"

namespace hdmnet {

namespace fs = std::filesystem;

double MethodSummary::ValidityFlag::precision() const {
  return declined ? static_cast<double>(declined_failures) / static_cast<double>(declined) : NAN;
}
double MethodSummary::ValidityFlag::recall() const {
  return failures ? static_cast<double>(declined_failures) / static_cast<double>(failures) : NAN;
}

geometry::PairError to_pair_error(const PairRecord& r) {
  geometry::PairError e;
  if (!r.valid || !std::isfinite(r.rte_m) || !std::isfinite(r.rre_deg)) {
    e.rte_m = e.rre_deg = std::numeric_limits<double>::infinity();
    e.success = false;
    return e;
  }
  e.rte_m = r.rte_m;
  e.rre_deg = r.rre_deg;
  e.success = r.success;
  return e;
}

namespace {

const char* kColumns[] = {"id",
                          "method",
                          "rte_m",
                          "rre_deg",
                          "success",
                          "valid",
                          "confidence",
                          "inliers",
                          "time_end_to_end_ms",
                          "time_method_ms",
                          "T_target_source",
                          "error",
                          "note",
                          "overlap",
                          "constraint",
                          "slip_ratio",
                          "turn_ratio"};
constexpr std::size_t kNumColumns = sizeof(kColumns) / sizeof(kColumns[0]);

std::size_t columns_of(PairsCsvLayout layout) {
  switch (layout) {
    case PairsCsvLayout::kBeforeNote:
      return 12;
    case PairsCsvLayout::kBeforeVerification:
      return 13;
    case PairsCsvLayout::kCurrent:
      break;
  }
  return kNumColumns;
}

// %.17g round-trips every double, so numbers read back from pairs.csv equal those of the run that wrote them.
std::string num(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

// Quoted when it holds a comma, quote or line break; line breaks become spaces (one record, one line).
std::string csv_field(std::string s) {
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  if (s.find_first_of(",\"") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

std::vector<std::string> split_csv_line(const std::string& line, const std::string& path, int line_no) {
  std::vector<std::string> fields;
  std::string cur;
  bool quoted = false, was_quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"') {
        if (i + 1 < line.size() && line[i + 1] == '"') {
          cur += '"';
          ++i;
        } else {
          quoted = false;
        }
      } else {
        cur += c;
      }
    } else if (c == '"' && cur.empty() && !was_quoted) {
      quoted = was_quoted = true;
    } else if (c == ',') {
      fields.push_back(cur);
      cur.clear();
      was_quoted = false;
    } else {
      cur += c;
    }
  }
  if (quoted) throw FileError(path, "unterminated quoted field", line_no);
  fields.push_back(cur);
  return fields;
}

double parse_num(const std::string& s, const std::string& path, int line, const char* column) {
  if (s == "nan") return std::numeric_limits<double>::quiet_NaN();
  if (s == "inf") return std::numeric_limits<double>::infinity();
  if (s == "-inf") return -std::numeric_limits<double>::infinity();
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || *end != '\0')
    throw FileError(path, std::string("column ") + column + ": '" + s + "' is not a number", line);
  return v;
}

bool parse_bool(const std::string& s, const std::string& path, int line, const char* column) {
  if (s == "1") return true;
  if (s == "0") return false;
  throw FileError(path, std::string("column ") + column + ": expected 0 or 1, got '" + s + "'", line);
}

PairRecord parse_row(const std::string& line, const std::string& path, int line_no, PairsCsvLayout layout) {
  const auto f = split_csv_line(line, path, line_no);
  const std::size_t columns = columns_of(layout);
  if (f.size() != columns)
    throw FileError(path, "expected " + std::to_string(columns) + " columns, got " + std::to_string(f.size()), line_no);
  PairRecord r;
  r.id = f[0];
  r.method = f[1];
  if (r.id.empty() || r.method.empty()) throw FileError(path, "empty id or method", line_no);
  r.rte_m = parse_num(f[2], path, line_no, "rte_m");
  r.rre_deg = parse_num(f[3], path, line_no, "rre_deg");
  r.success = parse_bool(f[4], path, line_no, "success");
  r.valid = parse_bool(f[5], path, line_no, "valid");
  r.confidence = parse_num(f[6], path, line_no, "confidence");
  const double inl = parse_num(f[7], path, line_no, "inliers");
  if (!(inl >= 0)) throw FileError(path, "column inliers: negative", line_no);
  r.inliers = static_cast<std::size_t>(inl);
  r.time_end_to_end_ms = parse_num(f[8], path, line_no, "time_end_to_end_ms");
  r.time_method_ms = parse_num(f[9], path, line_no, "time_method_ms");
  if (!f[10].empty()) {
    std::istringstream in(f[10]);
    std::array<double, 12> m{};
    std::string tok;
    for (auto& v : m) {
      if (!(in >> tok)) throw FileError(path, "column T_target_source: expected 12 numbers", line_no);
      v = parse_num(tok, path, line_no, "T_target_source");
    }
    if (in >> tok) throw FileError(path, "column T_target_source: more than 12 numbers", line_no);
    r.T_target_source = geometry::transform_from_3x4(m);
    r.has_estimate = true;
  }
  r.error = f[11];
  if (columns > 12) r.note = f[12];
  if (columns > 13) {
    r.overlap = parse_num(f[13], path, line_no, "overlap");
    r.constraint = parse_num(f[14], path, line_no, "constraint");
    r.slip_ratio = parse_num(f[15], path, line_no, "slip_ratio");
    r.turn_ratio = parse_num(f[16], path, line_no, "turn_ratio");
  }
  return r;
}

}  // namespace

std::string pairs_csv_header(PairsCsvLayout layout) {
  std::string h;
  for (std::size_t i = 0; i < columns_of(layout); ++i) h += (i ? "," : "") + std::string(kColumns[i]);
  return h + "\n";
}

std::string format_pairs_csv_row(const PairRecord& r, PairsCsvLayout layout) {
  std::string t;
  if (r.has_estimate) {
    const auto m = geometry::transform_to_3x4(r.T_target_source);
    for (std::size_t i = 0; i < m.size(); ++i) t += (i ? " " : "") + num(m[i]);
  }
  std::string row = csv_field(r.id) + "," + csv_field(r.method) + "," + num(r.rte_m) + "," + num(r.rre_deg) + "," +
                    (r.success ? "1" : "0") + "," + (r.valid ? "1" : "0") + "," + num(r.confidence) + "," +
                    std::to_string(r.inliers) + "," + num(r.time_end_to_end_ms) + "," + num(r.time_method_ms) + "," +
                    t + "," + csv_field(r.error);
  const std::size_t columns = columns_of(layout);
  if (columns > 12) row += "," + csv_field(r.note);
  if (columns > 13)
    row += "," + num(r.overlap) + "," + num(r.constraint) + "," + num(r.slip_ratio) + "," + num(r.turn_ratio);
  return row + "\n";
}

PairsCsvContent read_pairs_csv(const std::string& path) {
  PairsCsvContent out;
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    if (!fs::exists(path)) return out;
    throw FileError(path, std::string("cannot open: ") + std::strerror(errno));
  }
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (text.empty()) return out;
  std::size_t pos = 0;
  int line_no = 0;
  while (pos < text.size()) {
    const std::size_t nl = text.find('\n', pos);
    if (nl == std::string::npos) {  // a partial last line: the write it came from was interrupted
      out.truncated_tail = true;
      break;
    }
    const std::string line = text.substr(pos, nl - pos);
    ++line_no;
    if (line_no == 1) {
      bool known = false;
      for (PairsCsvLayout l :
           {PairsCsvLayout::kCurrent, PairsCsvLayout::kBeforeVerification, PairsCsvLayout::kBeforeNote})
        if (line + "\n" == pairs_csv_header(l)) out.layout = l, known = true;
      if (!known) throw FileError(path, "not an hdmnet pairs.csv (unexpected header '" + line + "')", 1);
    } else if (!line.empty()) {
      out.records.push_back(parse_row(line, path, line_no, out.layout));
    }
    pos = nl + 1;
    out.complete_bytes = pos;
  }
  return out;
}

PairsCsvAppender::PairsCsvAppender(const std::string& path) : path_(path) {
  fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) throw FileError(path, std::string("cannot open for appending: ") + std::strerror(errno));
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    ::close(fd_);
    fd_ = -1;
    throw FileError(path, "another hdmnet process is writing this file (it is locked); use another `out_dir`");
  }
  try {
    PairsCsvContent content = read_pairs_csv(path);
    existing_ = std::move(content.records);
    layout_ = content.layout;
    // Drop a partial last line so that the next row starts on a line of its own; write the header into a new file.
    if (::ftruncate(fd_, static_cast<off_t>(content.complete_bytes)) != 0)
      throw FileError(path, std::string("cannot cut off a partial last line: ") + std::strerror(errno));
    if (content.complete_bytes == 0) {
      const std::string h = pairs_csv_header();
      if (::pwrite(fd_, h.data(), h.size(), 0) != static_cast<ssize_t>(h.size()))
        throw FileError(path, std::string("cannot write the header: ") + std::strerror(errno));
    }
    ::fsync(fd_);
  } catch (...) {
    ::close(fd_);
    fd_ = -1;
    throw;
  }
}

PairsCsvAppender::~PairsCsvAppender() {
  if (fd_ >= 0) ::close(fd_);  // releases the lock
}

void PairsCsvAppender::append(const PairRecord& r) {
  const std::string row = format_pairs_csv_row(r, layout_);
  const off_t end = ::lseek(fd_, 0, SEEK_END);
  if (end < 0) throw FileError(path_, std::string("cannot seek: ") + std::strerror(errno));
  // One pwrite per row, then fsync: an interruption leaves at most this row partial, which the reader ignores.
  const ssize_t n = ::pwrite(fd_, row.data(), row.size(), end);
  if (n != static_cast<ssize_t>(row.size())) {
    const std::string why = n < 0 ? std::strerror(errno) : "short write (disk full?)";
    if (::ftruncate(fd_, end) != 0) {
      // Nothing more to do: the reader ignores a partial last line anyway.
    }
    throw FileError(path_, "cannot append a row: " + why);
  }
  ::fdatasync(fd_);
}

TimeStats time_stats(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  TimeStats s;
  s.n = v.size();
  if (v.empty()) return s;
  s.mean_ms = std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
  std::sort(v.begin(), v.end());
  const std::size_t h = v.size() / 2;
  s.median_ms = v.size() % 2 ? v[h] : 0.5 * (v[h - 1] + v[h]);
  return s;
}

std::vector<double> RecallCurveOptions::rte_thresholds_m() const {
  std::vector<double> t;
  for (int i = 0; i <= steps; ++i) t.push_back(max_rte_m * i / steps);
  return t;
}
std::vector<double> RecallCurveOptions::rre_thresholds_deg() const {
  std::vector<double> t;
  for (int i = 0; i <= steps; ++i) t.push_back(max_rre_deg * i / steps);
  return t;
}

std::vector<MethodSummary> summarize_records(const std::vector<PairRecord>& records,
                                             const std::vector<std::string>& methods,
                                             const std::vector<std::string>& labels,
                                             const geometry::SuccessCriteria& criteria,
                                             const RecallCurveOptions& curves) {
  if (curves.steps < 1) throw Error("recall curves need at least one step");
  std::vector<const PairRecord*> sorted;
  for (const auto& r : records) sorted.push_back(&r);
  std::stable_sort(sorted.begin(), sorted.end(),
                   [](const PairRecord* a, const PairRecord* b) { return a->id < b->id; });

  std::vector<MethodSummary> out;
  for (std::size_t m = 0; m < methods.size(); ++m) {
    MethodSummary s;
    s.method = methods[m];
    s.label = m < labels.size() && !labels[m].empty() ? labels[m] : methods[m];
    std::vector<geometry::PairError> errors;
    std::vector<double> e2e, only;
    std::map<std::string, MethodSummary::SequenceRecall> by_sequence;
    for (const PairRecord* r : sorted) {
      if (r->method != s.method) continue;
      geometry::PairError e = to_pair_error(*r);
      e.success = r->valid && criteria.met(e.rte_m, e.rre_deg);
      errors.push_back(e);
      if (const auto slash = r->id.find('/'); slash != std::string::npos && slash > 0) {
        auto& g = by_sequence[r->id.substr(0, slash)];
        g.sequence = r->id.substr(0, slash);
        ++g.pairs;
        g.successes += e.success;
      }
      (r->valid ? s.valid : s.failed)++;
      if (r->has_estimate && std::isfinite(r->rte_m) && std::isfinite(r->rre_deg)) {
        const bool failure = !criteria.met(r->rte_m, r->rre_deg);
        ++s.flag.estimates;
        s.flag.failures += failure;
        s.flag.declined += !r->valid;
        s.flag.declined_failures += failure && !r->valid;
      }
      e2e.push_back(r->time_end_to_end_ms);
      only.push_back(r->time_method_ms);
    }
    s.errors = summarize(errors);
    s.end_to_end = time_stats(e2e);
    s.method_only = time_stats(only);
    s.recall_rte = recall_curve_rte(errors, curves.rte_thresholds_m());
    s.recall_rre = recall_curve_rre(errors, curves.rre_thresholds_deg());
    for (auto& [name, g] : by_sequence) s.by_sequence.push_back(g);
    out.push_back(std::move(s));
  }
  return out;
}

namespace {
std::string pm(double mean, double std, int decimals) {
  if (!std::isfinite(mean)) return "–";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f ± %.*f", decimals, mean, decimals, std);
  return buf;
}
std::string fixed(double v, int decimals) {
  if (!std::isfinite(v)) return "–";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}
}  // namespace

std::string format_table_markdown(const std::vector<MethodSummary>& summaries, const std::string& caption) {
  std::string t;
  if (!caption.empty()) t += caption + "\n\n";
  t += "| Method | RTE (m) | RRE (°) | Recall | Time (ms) | Method time (ms) |\n";
  t += "|---|---|---|---|---|---|\n";
  for (const auto& s : summaries) {
    t += "| " + s.label + " | " + pm(s.errors.rte_mean_m, s.errors.rte_std_m, 3) + " | " +
         pm(s.errors.rre_mean_deg, s.errors.rre_std_deg, 3) + " | " +
         (s.errors.pairs ? fixed(100.0 * s.errors.recall, 2) + "%" : std::string("–")) + " | " +
         fixed(s.end_to_end.mean_ms, 0) + " | " + fixed(s.method_only.mean_ms, 0) + " |\n";
  }
  // Recall per sequence, when the pairs come from several: the columns are every sequence any method has.
  std::set<std::string> sequences;
  for (const auto& s : summaries)
    for (const auto& g : s.by_sequence) sequences.insert(g.sequence);
  if (sequences.size() < 2) return t;
  t += "\nRecall per sequence (successes / pairs):\n\n| Method |";
  for (const auto& q : sequences) t += " " + q + " |";
  t += "\n|---|";
  for (std::size_t i = 0; i < sequences.size(); ++i) t += "---|";
  t += "\n";
  for (const auto& s : summaries) {
    t += "| " + s.label + " |";
    for (const auto& q : sequences) {
      const auto g = std::find_if(s.by_sequence.begin(), s.by_sequence.end(),
                                  [&](const MethodSummary::SequenceRecall& x) { return x.sequence == q; });
      if (g == s.by_sequence.end() || g->pairs == 0) {
        t += " – |";
        continue;
      }
      t += " " + fixed(100.0 * static_cast<double>(g->successes) / static_cast<double>(g->pairs), 1) + "% (" +
           std::to_string(g->successes) + " / " + std::to_string(g->pairs) + ") |";
    }
    t += "\n";
  }
  return t;
}

void write_recall_plots(const std::string& out_dir, const std::vector<MethodSummary>& summaries,
                        const RecallCurveOptions& curves, const std::string& title_suffix,
                        const RecallPlotOptions& options) {
  auto make = [&](bool rte) {
    viz::Plot p;
    p.title = std::string(rte ? "Recall vs RTE threshold" : "Recall vs RRE threshold") +
              (title_suffix.empty() ? "" : " – " + title_suffix);
    p.x.label = rte ? "RTE threshold (m)" : "RRE threshold (°)";
    p.x.min = 0;
    p.x.max = rte ? curves.max_rte_m : curves.max_rre_deg;
    p.y.label = "Recall (%)";
    // A little headroom, so that curves at 0% and 100% are not hidden under the frame.
    p.y.min = -0.01;
    p.y.max = 1.02;
    p.y.tick_label_scale = 100;
    p.legend = viz::LegendPosition::kBottomRight;
    const std::vector<double> x = rte ? curves.rte_thresholds_m() : curves.rre_thresholds_deg();
    for (const auto& s : summaries) {
      viz::Series line;
      line.label = s.label;
      line.x = x;
      line.y = rte ? s.recall_rte : s.recall_rre;
      p.series.push_back(std::move(line));
    }
    return p;
  };
  viz::ImageOptions io;
  io.width_px = options.width_px;
  io.height_px = options.height_px;
  const viz::Plot rte = make(true), rre = make(false);
  viz::write_png((fs::path(out_dir) / "recall_rte.png").string(), rte, io);
  viz::write_png((fs::path(out_dir) / "recall_rre.png").string(), rre, io);
  viz::write_png_grid((fs::path(out_dir) / "recall_curves.png").string(), {rte, rre}, 2, io);
}

}  // namespace hdmnet
