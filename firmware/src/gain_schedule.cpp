#include "aslpd/gain_schedule.hpp"

#include <cmath>

namespace aslpd {

namespace {
double raw_beta(const ScheduleConfig& c, int j) {
  switch (c.kind) {
    case ScheduleKind::kPaper: return j == 0 ? 1.0 : 2.0 * j;
    case ScheduleKind::kConstant: return c.a;
    case ScheduleKind::kLinear: return c.a + c.b * j;
    case ScheduleKind::kGeometric: return std::pow(c.r, j);
  }
  return 1.0;
}
}  // namespace

Code GainSchedule::configure(const ScheduleConfig& cfg) {
  configured_ = false;
  const bool finite = std::isfinite(cfg.a) && std::isfinite(cfg.b) && std::isfinite(cfg.r);
  if (!finite || std::isnan(cfg.cap)) return Code::kConfigScheduleInvalid;
  switch (cfg.kind) {
    case ScheduleKind::kPaper: break;
    case ScheduleKind::kConstant:
      if (cfg.a < 1.0) return Code::kConfigScheduleInvalid;
      break;
    case ScheduleKind::kLinear:
      if (cfg.a < 1.0 || cfg.b < 0.0) return Code::kConfigScheduleInvalid;
      break;
    case ScheduleKind::kGeometric:
      if (cfg.r < 1.0) return Code::kConfigScheduleInvalid;
      break;
    default: return Code::kConfigScheduleInvalid;
  }
  if (cfg.cap < raw_beta(cfg, 0)) return Code::kConfigScheduleInvalid;
  cfg_ = cfg;
  configured_ = true;
  return Code::kOk;
}

double GainSchedule::beta(int iteration) const {
  if (!configured_ || iteration < 0) return 1.0;
  const double b = raw_beta(cfg_, iteration);
  return b < cfg_.cap ? b : cfg_.cap;
}

}  // namespace aslpd
