// Identity hashes for learned profiles: a profile is only valid for the task
// and the plant (or drive calibration) it was learned on.
#include <cstring>

#include "aslpd/config/config.hpp"

namespace aslpd::config {

namespace {

// FNV-1a, 64 bit: small, stable across builds, good enough to tell two
// configurations apart (not a security property).
class Fnv {
 public:
  void bytes(const void* p, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) {
      h_ ^= b[i];
      h_ *= 1099511628211ULL;
    }
  }
  void f64(double v) { bytes(&v, sizeof v); }
  void i64(std::int64_t v) { bytes(&v, sizeof v); }
  std::uint64_t value() const { return h_; }

 private:
  std::uint64_t h_ = 14695981039346656037ULL;
};

}  // namespace

std::uint64_t reference_hash(const Config& cfg, const TrajectoryData& trajectory) {
  Fnv h;
  h.i64(static_cast<std::int64_t>(cfg.task.reference));
  // A run-up or run-out makes another task (hashed only when present: older profiles of the
  // plain reference keep their hash).
  if (cfg.task.run_up_s != 0.0 || cfg.task.run_out_s != 0.0) {
    h.f64(cfg.task.run_up_s);
    h.f64(cfg.task.run_out_s);
  }
  if (cfg.task.reference == ReferenceKind::kTrajectoryFile) {
    // The samples, not the file name: a renamed file is the same task.
    h.i64(trajectory.joints);
    h.f64(trajectory.dt_s);
    for (const auto* col : {&trajectory.q_rad, &trajectory.qdot_rad_s, &trajectory.qddot_rad_s2}) {
      h.bytes(col->data(), col->size() * sizeof(double));
    }
  }
  return h.value();
}

std::uint64_t calibration_hash(const Config& cfg) {
  Fnv h;
  h.i64(static_cast<std::int64_t>(cfg.backend.kind));
  if (cfg.backend.kind != BackendKind::kCia402) {
    h.i64(static_cast<std::int64_t>(cfg.backend.plant));
    h.f64(cfg.backend.disturbance_scale);
    h.i64(cfg.backend.substeps);
    h.i64(cfg.backend.actuation_delay_ticks);
  }
  for (const JointConfig& j : cfg.joints) {
    h.i64(j.node_id);
    h.i64(j.encoder_counts_per_rev);
    h.f64(j.gear_ratio);
    h.i64(j.sign);
    h.f64(j.offset_rad);
    h.f64(j.motor_rated_torque_Nm);
    // The velocity scale of a drive (0x606C units) is calibration too.
    if (cfg.backend.kind == BackendKind::kCia402) h.i64(j.velocity_units_per_rev_s);
    // With scale_from_drive the drive's scale rules, whatever the file says: another
    // calibration (hashed only when set: existing profiles keep their hash).
    if (cfg.backend.kind == BackendKind::kCia402 && j.scale_from_drive) h.i64(0x5CA1E);
    // joints[i].eds is not hashed: it only validates the configuration (the scales above are
    // what the drive is driven with), and a moved or renamed EDS is the same calibration.
  }
  return h.value();
}

}  // namespace aslpd::config
