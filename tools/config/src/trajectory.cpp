#include "aslpd/config/trajectory.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace aslpd::config {

namespace {

// Stop listing row errors after this many: the first ones say what is wrong.
constexpr int kMaxRowErrors = 12;

struct Raw {
  int joints = 0;
  std::vector<std::string> columns;
  std::vector<int> lines;  // CSV line of each row
  std::vector<double> t;
  std::vector<double> q, v, a;  // row-major, joints per row
};

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return {};
  return s.substr(b, s.find_last_not_of(" \t\r") - b + 1);
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) out.push_back(trim(cell));
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

bool parse_number(const std::string& s, double& out) {
  if (s.empty() || s.find_first_not_of("0123456789+-.eE") != std::string::npos) return false;
  const char* b = s.data();
  const char* e = b + s.size();
  if (*b == '+') ++b;
  const auto r = std::from_chars(b, e, out);
  return r.ec == std::errc{} && r.ptr == e && std::isfinite(out);
}

std::string g(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

// Cubic Hermite on one interval of length h, s in [0, 1].
double hermite(double s, double h, double p0, double d0, double p1, double d1) {
  const double s2 = s * s;
  const double s3 = s2 * s;
  return (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * h * d0 + (-2 * s3 + 3 * s2) * p1 +
         (s3 - s2) * h * d1;
}

class Checker {
 public:
  Checker(const std::string& name, std::vector<Diagnostic>& d) : name_(name), diags_(d) {}
  void row_error(int line, int column, const std::string& key, int row, const std::string& msg) {
    ++errors_;
    if (errors_ <= kMaxRowErrors) {
      diags_.push_back(Diagnostic{name_, line, column, key, "row " + std::to_string(row) + ": " + msg, false});
    } else if (errors_ == kMaxRowErrors + 1) {
      diags_.push_back(Diagnostic{name_, line, 0, "", "further errors not listed", false});
    }
  }
  void error(int line, const std::string& key, const std::string& msg) {
    ++errors_;
    diags_.push_back(Diagnostic{name_, line, line > 0 ? 1 : 0, key, msg, false});
  }
  void warning(int line, const std::string& msg) {
    diags_.push_back(Diagnostic{name_, line, 1, "t_s", msg, true});
  }
  int errors() const { return errors_; }

 private:
  const std::string& name_;
  std::vector<Diagnostic>& diags_;
  int errors_ = 0;
};

bool read_raw(const std::string& text, int expected_joints, Raw& raw, Checker& chk) {
  std::istringstream in(text);
  std::string line;
  int lineno = 0;
  bool header = false;
  while (std::getline(in, line)) {
    ++lineno;
    const std::string t = trim(line);
    if (t.empty() || t[0] == '#') continue;
    const std::vector<std::string> cells = split(t);
    if (!header) {
      header = true;
      raw.columns = cells;
      if (cells.size() < 4 || (cells.size() - 1) % 3 != 0) {
        chk.error(lineno, "header", "expected t_s then q, qdot, qddot per joint (1 + 3n columns), got " +
                                        std::to_string(cells.size()) + " columns");
        return false;
      }
      raw.joints = static_cast<int>((cells.size() - 1) / 3);
      for (std::size_t c = 0; c < cells.size(); ++c) {
        const std::string j = std::to_string((c - 1) / 3 + 1);
        const char* unit[] = {"q" , "qdot", "qddot"};
        const char* suffix[] = {"_rad", "_rad_s", "_rad_s2"};
        const std::string want = c == 0 ? "t_s" : unit[(c - 1) % 3] + j + suffix[(c - 1) % 3];
        if (cells[c] != want) {
          chk.error(lineno, "header", "column " + std::to_string(c + 1) + " must be named " + want +
                                          ", got '" + cells[c] + "'");
        }
      }
      if (expected_joints > 0 && raw.joints != expected_joints) {
        chk.error(lineno, "header", "the file has " + std::to_string(raw.joints) +
                                        " joints, the configuration " + std::to_string(expected_joints));
      }
      if (chk.errors() > 0) return false;
      continue;
    }
    const int row = static_cast<int>(raw.t.size()) + 1;
    if (cells.size() != raw.columns.size()) {
      chk.row_error(lineno, 1, "", row, "expected " + std::to_string(raw.columns.size()) +
                                            " values, got " + std::to_string(cells.size()));
      continue;
    }
    double vals[1 + 3 * kMaxJoints]{};
    bool good = true;
    for (std::size_t c = 0; c < cells.size() && c < std::size(vals); ++c) {
      if (!parse_number(cells[c], vals[c])) {
        chk.row_error(lineno, static_cast<int>(c + 1), raw.columns[c], row,
                      "expected a finite number, got '" + cells[c] + "'");
        good = false;
      }
    }
    if (!good) continue;
    raw.lines.push_back(lineno);
    raw.t.push_back(vals[0]);
    for (int i = 0; i < raw.joints; ++i) {
      raw.q.push_back(vals[1 + 3 * i]);
      raw.v.push_back(vals[2 + 3 * i]);
      raw.a.push_back(vals[3 + 3 * i]);
    }
  }
  if (!header) chk.error(0, "header", "the file is empty");
  return chk.errors() == 0;
}

// Time, then the agreement of each column with the derivative of the one
// before it, then the jerk. Row numbers count data rows from 1.
void check_raw(const Raw& raw, const TrajectoryFileConfig& cfg, Checker& chk) {
  const std::size_t rows = raw.t.size();
  const auto n = static_cast<std::size_t>(raw.joints);
  if (rows < 4) {
    chk.error(raw.lines.empty() ? 0 : raw.lines.back(), "t_s",
              "at least 4 rows are needed, got " + std::to_string(rows));
    return;
  }
  if (raw.t[0] != 0.0) chk.row_error(raw.lines[0], 1, "t_s", 1, "time must start at 0, got " + g(raw.t[0]));
  for (std::size_t r = 1; r < rows; ++r) {
    if (!(raw.t[r] > raw.t[r - 1])) {
      chk.row_error(raw.lines[r], 1, "t_s", static_cast<int>(r + 1),
                    "time must increase strictly, got " + g(raw.t[r]) + " after " + g(raw.t[r - 1]));
    }
  }
  if (chk.errors() > 0) return;
  for (std::size_t i = 0; i < n; ++i) {
    double peak_v = 0.0;
    double peak_a = 0.0;
    for (std::size_t r = 0; r < rows; ++r) {
      peak_v = std::max(peak_v, std::fabs(raw.v[r * n + i]));
      peak_a = std::max(peak_a, std::fabs(raw.a[r * n + i]));
    }
    // 1-based CSV columns of this joint's q, qdot, qddot: 2 + 3i, 3 + 3i, 4 + 3i.
    const auto col = [&](int k) { return static_cast<int>(2 + 3 * i) + k; };
    for (std::size_t r = 1; r < rows; ++r) {
      const double h = raw.t[r] - raw.t[r - 1];
      const std::size_t a = (r - 1) * n + i;
      const std::size_t b = r * n + i;
      const int row = static_cast<int>(r + 1);
      // Trapezoid rule: (q1 - q0) / h = (v0 + v1) / 2 up to h^2 q''' / 12.
      const double dq = (raw.q[b] - raw.q[a]) / h;
      const double vm = 0.5 * (raw.v[a] + raw.v[b]);
      const double tol_v = cfg.consistency_tolerance * std::max(peak_v, std::fabs(dq)) + 1e-9;
      if (std::fabs(dq - vm) > tol_v) {
        chk.row_error(raw.lines[r], col(1), raw.columns[static_cast<std::size_t>(col(1) - 1)], row,
                      "velocity disagrees with the derivative of position: (dq/dt) = " + g(dq) +
                          " rad/s, mean velocity " + g(vm) + " rad/s (tolerance " + g(tol_v) + ")");
      }
      const double dv = (raw.v[b] - raw.v[a]) / h;
      const double am = 0.5 * (raw.a[a] + raw.a[b]);
      const double tol_a = cfg.consistency_tolerance * std::max(peak_a, std::fabs(dv)) + 1e-9;
      if (std::fabs(dv - am) > tol_a) {
        chk.row_error(raw.lines[r], col(2), raw.columns[static_cast<std::size_t>(col(2) - 1)], row,
                      "acceleration disagrees with the derivative of velocity: (dv/dt) = " + g(dv) +
                          " rad/s2, mean acceleration " + g(am) + " rad/s2 (tolerance " + g(tol_a) + ")");
      }
      const double jerk = (raw.a[b] - raw.a[a]) / h;
      if (std::fabs(jerk) > cfg.max_jerk_rad_s3) {
        chk.row_error(raw.lines[r], col(2), raw.columns[static_cast<std::size_t>(col(2) - 1)], row,
                      "trajectory not smooth: jerk " + g(jerk) + " rad/s3 exceeds max_jerk_rad_s3 = " +
                          g(cfg.max_jerk_rad_s3));
      }
    }
  }
}

// Onto a uniform grid: the data as it is when already uniform (to 1 ppm of
// the step), else resampled at the median step with the same interpolation
// SampledReference uses, and a warning.
// A 5 s task at 100 kHz is 500 000 rows; ten million is far beyond any real task.
constexpr std::size_t kMaxResampledRows = 10'000'000;

void to_uniform(const Raw& raw, TrajectoryData& out, Checker& chk) {
  const std::size_t rows = raw.t.size();
  const auto n = static_cast<std::size_t>(raw.joints);
  std::vector<double> steps(rows - 1);
  for (std::size_t r = 1; r < rows; ++r) steps[r - 1] = raw.t[r] - raw.t[r - 1];
  std::vector<double> sorted = steps;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
  const double dt = sorted[sorted.size() / 2];
  const auto [lo, hi] = std::minmax_element(steps.begin(), steps.end());
  out.joints = raw.joints;
  out.dt_s = dt;
  if (*hi - *lo <= 1e-6 * dt) {
    out.dt_s = raw.t.back() / static_cast<double>(rows - 1);
    out.q_rad = raw.q;
    out.qdot_rad_s = raw.v;
    out.qddot_rad_s2 = raw.a;
    return;
  }
  // Bound the grid before sizing anything: a file with one tiny step and a
  // long duration (t = 0, 1e-9, 2e-9, 1000) would ask for terabytes, and a
  // huge duration for more rows than a size_t holds (found by fuzzing).
  const double rows_wanted = std::floor(raw.t.back() / dt + 1e-9) + 1.0;
  if (!std::isfinite(rows_wanted) || rows_wanted > static_cast<double>(kMaxResampledRows)) {
    chk.error(raw.lines[static_cast<std::size_t>(lo - steps.begin()) + 1], "t_s",
              "non-uniform sampling: resampling at the median step " + g(dt) + " s would need " +
                  g(rows_wanted) + " rows (at most " + std::to_string(kMaxResampledRows) +
                  "); sample the file uniformly");
    return;
  }
  const auto m = static_cast<std::size_t>(rows_wanted);
  chk.warning(raw.lines[static_cast<std::size_t>(lo - steps.begin()) + 1],
              "non-uniform sampling (step " + g(*lo) + " to " + g(*hi) + " s): resampled onto " +
                  std::to_string(m) + " samples " + g(dt) + " s apart");
  out.q_rad.assign(m * n, 0.0);
  out.qdot_rad_s.assign(m * n, 0.0);
  out.qddot_rad_s2.assign(m * n, 0.0);
  std::size_t k = 0;
  for (std::size_t r = 0; r < m; ++r) {
    const double t = std::min(static_cast<double>(r) * dt, raw.t.back());
    while (k + 2 < rows && raw.t[k + 1] < t) ++k;
    const double h = raw.t[k + 1] - raw.t[k];
    const double s = std::clamp((t - raw.t[k]) / h, 0.0, 1.0);
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t a = k * n + i;
      const std::size_t b = (k + 1) * n + i;
      out.q_rad[r * n + i] = hermite(s, h, raw.q[a], raw.v[a], raw.q[b], raw.v[b]);
      out.qdot_rad_s[r * n + i] = hermite(s, h, raw.v[a], raw.a[a], raw.v[b], raw.a[b]);
      out.qddot_rad_s2[r * n + i] = raw.a[a] + s * (raw.a[b] - raw.a[a]);
    }
  }
}

}  // namespace

bool parse_trajectory_csv(const std::string& text, const std::string& name,
                          const TrajectoryFileConfig& cfg, int expected_joints,
                          TrajectoryData& out, std::vector<Diagnostic>& diags) {
  out = TrajectoryData{};
  Checker chk(name, diags);
  Raw raw;
  if (!read_raw(text, expected_joints, raw, chk)) return false;
  if (raw.joints > kMaxJoints) {
    chk.error(0, "header", "at most " + std::to_string(kMaxJoints) + " joints");
    return false;
  }
  check_raw(raw, cfg, chk);
  if (chk.errors() > 0) return false;
  to_uniform(raw, out, chk);
  return chk.errors() == 0;
}

bool load_trajectory_csv(const TrajectoryFileConfig& cfg, int expected_joints,
                         TrajectoryData& out, std::vector<Diagnostic>& diags) {
  std::ifstream in(cfg.path, std::ios::binary);
  if (!in) {
    diags.push_back(Diagnostic{cfg.path, 0, 0, "", "cannot open the trajectory file", false});
    return false;
  }
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_trajectory_csv(ss.str(), cfg.path, cfg, expected_joints, out, diags);
}

bool SampledReference::configure(const TrajectoryData& data) {
  data_ = nullptr;
  if (data.joints < 1 || data.joints > kMaxJoints || data.rows() < 2 || !(data.dt_s > 0.0)) return false;
  data_ = &data;
  return true;
}

void SampledReference::sample(double t_s, ReferenceSample& out) const {
  const int n = joints();
  out.q_rad.resize(n);  // fixed-capacity vectors: no allocation
  out.qdot_rad_s.resize(n);
  out.qddot_rad_s2.resize(n);
  if (data_ == nullptr) return;
  const std::size_t last = data_->rows() - 1;
  const double u = std::clamp(t_s / data_->dt_s, 0.0, static_cast<double>(last));
  const std::size_t k = std::min(static_cast<std::size_t>(u), last - 1);
  const double s_eval = u - static_cast<double>(k);  // in [0, 1]
  const double h = data_->dt_s;
  const auto un = static_cast<std::size_t>(n);
  for (int i = 0; i < n; ++i) {
    const std::size_t a = k * un + static_cast<std::size_t>(i);
    const std::size_t b = a + un;
    const double* q = data_->q_rad.data();
    const double* v = data_->qdot_rad_s.data();
    const double* acc = data_->qddot_rad_s2.data();
    out.q_rad(i) = hermite(s_eval, h, q[a], v[a], q[b], v[b]);
    out.qdot_rad_s(i) = hermite(s_eval, h, v[a], acc[a], v[b], acc[b]);
    out.qddot_rad_s2(i) = acc[a] + s_eval * (acc[b] - acc[a]);
  }
}

}  // namespace aslpd::config
