// Whether a saved profile fits the run, and which generation to use.
#include <cmath>
#include <cstdio>

#include "aslpd/profile/profile.hpp"

namespace aslpd::profile {

namespace {

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

std::string hex(std::uint64_t v) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

const char* backend_name(std::uint32_t k) {
  switch (k) {
    case 0: return "in-process";
    case 1: return "sim-can";
    case 2: return "cia402";
    default: return "unknown";
  }
}

std::string differs(const char* field, const std::string& file, const std::string& config) {
  return std::string(field) + " differs: the profile has " + file + ", the configuration " + config;
}

}  // namespace

std::string compare(const ProfileHeader& f, const ProfileHeader& e, bool allow_other_backend,
                    std::vector<std::string>& warnings) {
  if (f.joints != e.joints) {
    return differs("joints", std::to_string(f.joints), std::to_string(e.joints));
  }
  if (f.rate_hz != e.rate_hz) return differs("rate_hz", num(f.rate_hz), num(e.rate_hz));
  if (f.samples != e.samples) {
    return differs("duration", num(f.duration_s) + " s (" + std::to_string(f.samples) + " samples)",
                   num(e.duration_s) + " s (" + std::to_string(e.samples) + " samples)");
  }
  if (f.reference_hash != e.reference_hash) {
    return differs("reference", "hash " + hex(f.reference_hash), "hash " + hex(e.reference_hash));
  }
  const bool same_backend = f.backend_kind == e.backend_kind;
  if (!same_backend && !allow_other_backend) {
    // A profile learned on the simulated plant must not drive motors unasked.
    return differs("backend", backend_name(f.backend_kind), backend_name(e.backend_kind)) +
           " (set profile.allow_other_backend: true to use it anyway)";
  }
  if (same_backend && f.calibration_hash != e.calibration_hash) {
    return differs("calibration", "hash " + hex(f.calibration_hash),
                   "hash " + hex(e.calibration_hash)) +
           " (plant or drive scaling changed)";
  }
  if (f.feedback_delay_ticks != e.feedback_delay_ticks) {
    warnings.push_back("feedback delay differs: profile " + std::to_string(f.feedback_delay_ticks) +
                       " ticks, configuration " + std::to_string(e.feedback_delay_ticks));
  }
  for (std::uint32_t i = 0; i < f.joints && i < kMaxJoints; ++i) {
    if (f.kp0_Nm_per_rad[i] != e.kp0_Nm_per_rad[i] || f.kd0_Nm_s_per_rad[i] != e.kd0_Nm_s_per_rad[i]) {
      warnings.push_back("gains of joint " + std::to_string(i + 1) +
                         " differ from those the profile was learned with");
    }
  }
  if (f.schedule_kind != e.schedule_kind || f.schedule_a != e.schedule_a ||
      f.schedule_b != e.schedule_b || f.schedule_r != e.schedule_r ||
      f.schedule_cap != e.schedule_cap) {
    warnings.push_back("gain schedule differs from the one the profile was learned with");
  }
  return {};
}

LoadOutcome load_profile(const std::string& path, const ProfileHeader& expected,
                         bool allow_other_backend) {
  LoadOutcome out;
  std::string why;
  ReadStatus st = read_profile_file(path, out.header, out.samples, why);
  if (st == ReadStatus::kMissing && read_profile_file(previous_path(path), out.header, out.samples,
                                                      why) == ReadStatus::kMissing) {
    out.message = "no saved profile at " + path + ": starting from T^-1 = 0";
    return out;
  }
  if (st != ReadStatus::kOk) {
    // A damaged newest file: the previous generation is a complete profile.
    out.message = why + "; trying the previous generation " + previous_path(path);
    std::string why_prev;
    st = read_profile_file(previous_path(path), out.header, out.samples, why_prev);
    if (st != ReadStatus::kOk) {
      out.message += "\n" + why_prev + ": starting from T^-1 = 0";
      out.samples.clear();
      return out;
    }
    out.from_previous = true;
  }
  const std::string refusal = compare(out.header, expected, allow_other_backend, out.warnings);
  if (!refusal.empty()) {
    out.kind = LoadOutcome::Kind::kRefused;
    out.message += (out.message.empty() ? "" : "\n") + std::string("profile ") +
                   (out.from_previous ? previous_path(path) : path) + " refused: " + refusal;
    out.samples.clear();
    return out;
  }
  out.kind = LoadOutcome::Kind::kLoaded;
  out.message += (out.message.empty() ? "" : "\n") + std::string("loaded profile ") +
                 (out.from_previous ? previous_path(path) : path) + " (iteration " +
                 std::to_string(out.header.iteration) + ")";
  return out;
}

}  // namespace aslpd::profile
