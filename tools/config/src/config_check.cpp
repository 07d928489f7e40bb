// Cross-field rules: what no single key can check on its own.
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "aslpd/config/config.hpp"
#include "aslpd/gain_bound.hpp"
#include "aslpd/reference.hpp"
#include "aslpd/run_up_reference.hpp"
#include "aslpd/sim/serial_arm.hpp"
#include "config_internal.hpp"

namespace aslpd::config {

const char* to_string(BackendKind k) {
  switch (k) {
    case BackendKind::kInProcess:
      return "in-process";
    case BackendKind::kSimCan:
      return "sim-can";
    case BackendKind::kCia402:
      return "cia402";
  }
  return "?";
}
const char* to_string(PlantModel m) {
  return m == PlantModel::kSerialArm ? "serial-arm" : "fivebar";
}
const char* to_string(GravityModelKind g) {
  return g == GravityModelKind::kSerialArmPaper ? "serial-arm-paper" : "none";
}
const char* to_string(ReferenceKind k) {
  switch (k) {
    case ReferenceKind::kPaperSerial:
      return "paper-serial";
    case ReferenceKind::kFiveBarAbc:
      return "fivebar-abc";
    case ReferenceKind::kTrajectoryFile:
      return "trajectory-file";
  }
  return "?";
}

namespace {

// Worst-case bits of a classic CAN frame with 11-bit identifier and n data
// bytes, bit stuffing included (Davis et al., 2007): 8n + 47 + floor((34 + 8n - 1) / 4).
double frame_bits(int data_bytes) {
  return 8.0 * data_bytes + 47.0 + std::floor((34.0 + 8.0 * data_bytes - 1.0) / 4.0);
}

// The five-bar A -> B -> C task: two segments of 0.25 s (sim/fivebar AbcTask).
constexpr double kFiveBarAbcDuration_s = 0.5;

std::string g(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}
std::string f0(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.0f", v);
  return buf;
}

}  // namespace

double bus_bits_per_cycle(const Config& cfg) {
  const int n = cfg.joint_count();
  switch (cfg.backend.kind) {
    case BackendKind::kInProcess:
      return 0.0;
    case BackendKind::kCia402: {
      // Per cycle: SYNC; per drive an RPDO (controlword + target torque, 4 B)
      // and the TPDOs: statusword + position (6 B) and velocity (4 B) when the
      // statusword is cyclic, position + velocity (8 B) when it is event-driven.
      const double tpdo = cfg.backend.bus.pdo_layout == PdoLayout::kStatuswordCyclic
                              ? frame_bits(6) + frame_bits(4)
                              : frame_bits(8);
      // With brake.control the brake bit travels in the RPDO too (0x60FE:01, 4 B more:
      // hal/cia402 brake_pdo.cpp).
      double bits = frame_bits(0);
      for (const JointConfig& j : cfg.joints) bits += frame_bits(j.brake_control ? 8 : 4) + tpdo;
      return bits;
    }
    case BackendKind::kSimCan:
      // Estimate until the sim protocol (issue 4) fixes its frames: one 8-byte
      // command and one 8-byte state reply per joint and tick.
      return n * 2.0 * frame_bits(8);
  }
  return 0.0;
}

namespace {

double reference_duration_s(const LoadResult& res) {
  switch (res.config.task.reference) {
    case ReferenceKind::kPaperSerial: {
      SinusoidReference r;
      SinusoidReference::make_paper_serial(r);
      return r.duration_s();
    }
    case ReferenceKind::kFiveBarAbc:
      return kFiveBarAbcDuration_s;
    case ReferenceKind::kTrajectoryFile:
      return res.trajectory.duration_s();
  }
  return 0.0;
}

}  // namespace

double task_duration_s(const LoadResult& res) {
  // RunUpReference: run-up + the reference + run-out, learned as one task.
  return res.config.task.run_up_s + reference_duration_s(res) + res.config.task.run_out_s;
}

ControllerConfig to_controller_config(const Config& cfg) {
  ControllerConfig c{};
  const int n = cfg.joint_count();
  c.joints = n;
  c.kp0.resize(n);
  c.kd0.resize(n);
  for (int i = 0; i < n; ++i) {
    const auto u = static_cast<std::size_t>(i);
    c.kp0(i) = u < cfg.controller.kp0_Nm_per_rad.size() ? cfg.controller.kp0_Nm_per_rad[u] : 0.0;
    c.kd0(i) =
        u < cfg.controller.kd0_Nm_s_per_rad.size() ? cfg.controller.kd0_Nm_s_per_rad[u] : 0.0;
    if (i < kMaxJoints) {
      c.limits[i] = cfg.joints[u].limits;
      c.limits[i].max_torque_Nm = cfg.joints[u].max_torque_Nm;
    }
  }
  c.schedule = cfg.controller.schedule;
  c.period_s = 1.0 / cfg.task.rate_hz;
  c.feedforward_enabled = cfg.controller.feedforward;
  return c;
}

namespace detail {

namespace {

void error(Context& ctx, const std::string& key, const std::string& msg) {
  const auto [line, col] = ctx.locate(key);
  ctx.error_at(line, col, key, msg);
}

}  // namespace

namespace {

// The paper arm's nominal inertia D(q) (sim/), for the gain bound at load time.
class PaperArmInertia final : public InertiaModel {
 public:
  int joints() const override { return 2; }
  void inertia(const JointVector& q_rad, JointMatrix& d_kgm2) const override {
    d_kgm2 = model_.inertia(Eigen::Vector2d(q_rad(0), q_rad(1)));
  }

 private:
  sim::SerialArmModel model_{};
};

// Issue 14: on a real arm beta is bounded, by the robust variant's gain bound or by an
// explicit controller.schedule.cap. The paper's beta = 2j grows without limit while the
// sampled loop's gain margin does not (firmware/gain_bound.hpp): refused here, naming the
// iteration at which beta crosses the bound a robust section would apply (its default
// safety factor, the drives' one tick of delay). Virtual backends keep the paper's law.
void check_hardware_schedule(Context& ctx, const LoadResult& res) {
  const Config& cfg = res.config;
  const RobustConfig& rb = cfg.controller.robust;
  if (!cfg.real_arm_backend()) return;
  if (rb.enabled && rb.gain_bound != GainBoundMode::kOff) return;  // capped (or refused) at run
  if (std::isfinite(cfg.controller.schedule.cap)) return;          // the explicit cap
  const std::string key = "controller.schedule.cap";
  const std::string fix =
      "give controller.schedule.cap (at most the bound) or a controller.robust section "
      "(gain_bound: cap or refuse)";
  if (cfg.task.gravity_model != GravityModelKind::kSerialArmPaper || cfg.joint_count() != 2) {
    error(ctx, key,
          "on a real arm (cia402, virtual_drives false) beta must be bounded, and without a "
          "nominal arm model (task.gravity_model: none) no gain bound can be computed: " +
              fix);
    return;
  }
  SinusoidReference sinusoid;
  SampledReference sampled;
  const Reference* ref = nullptr;
  if (cfg.task.reference == ReferenceKind::kPaperSerial) {
    SinusoidReference::make_paper_serial(sinusoid);
    ref = &sinusoid;
  } else if (cfg.task.reference == ReferenceKind::kTrajectoryFile && sampled.configure(res.trajectory)) {
    ref = &sampled;
  }
  RunUpReference extended;
  if (ref != nullptr && (cfg.task.run_up_s != 0.0 || cfg.task.run_out_s != 0.0)) {
    ref = ok(extended.configure(*ref, cfg.task.run_up_s, cfg.task.run_out_s)) ? &extended : nullptr;
  }
  GainBoundConfig gb{};
  gb.period_s = 1.0 / cfg.task.rate_hz;
  gb.delay_ticks = kCia402DelayTicks;
  gb.safety_factor = RobustConfig{}.bound_safety;
  const ControllerConfig cc = to_controller_config(cfg);
  const PaperArmInertia nominal;
  GainBound bound{};
  if (ref == nullptr || !ok(compute_gain_bound(gb, cc.kd0, *ref, nominal, bound))) {
    error(ctx, key, "on a real arm (cia402, virtual_drives false) beta must be bounded: " + fix);
    return;
  }
  GainSchedule law;
  if (!ok(law.configure(cfg.controller.schedule))) return;  // reported above
  // beta is non-decreasing: the first iteration past the bound, searched far beyond any run.
  constexpr int kSearchIterations = 1'000'000;
  for (int j = 0; j < kSearchIterations; ++j) {
    if (law.beta(j) > bound.beta_max) {
      char text[512];
      std::snprintf(text, sizeof text,
                    "on a real arm (cia402, virtual_drives false) the schedule is unbounded: it "
                    "crosses the gain bound beta < %.4g (stability limit %.4g at %g Hz with %d "
                    "tick of delay, x safety %g) at iteration %d (beta(%d) = %g); ",
                    bound.beta_max, bound.beta_limit, cfg.task.rate_hz, kCia402DelayTicks,
                    gb.safety_factor, j, j, law.beta(j));
      error(ctx, key, text + fix);
      return;
    }
  }
}

}  // namespace

void check_config(Context& ctx, const std::vector<JointLimits>& limits, LoadResult& res) {
  Config& cfg = res.config;
  const int n = cfg.joint_count();
  const auto un = static_cast<std::size_t>(n);
  if (n > kMaxJoints) {
    error(ctx, "joints",
          "at most " + std::to_string(kMaxJoints) + " joints, got " + std::to_string(n));
    return;
  }
  const bool simulated = cfg.backend.kind != BackendKind::kCia402;
  if (simulated && n != 2) {
    error(ctx, "joints",
          std::string("the ") + to_string(cfg.backend.plant) +
              " plant has 2 joints, the file lists " + std::to_string(n));
  }
  if (cfg.controller.kp0_Nm_per_rad.size() != un) {
    error(ctx, "controller.kp0_Nm_per_rad",
          "expected one gain per joint (" + std::to_string(n) + "), got " +
              std::to_string(cfg.controller.kp0_Nm_per_rad.size()));
  }
  if (cfg.controller.kd0_Nm_s_per_rad.size() != un) {
    error(ctx, "controller.kd0_Nm_s_per_rad",
          "expected one gain per joint (" + std::to_string(n) + "), got " +
              std::to_string(cfg.controller.kd0_Nm_s_per_rad.size()));
  }
  if (!limits.empty() && limits.size() != un) {
    error(ctx, "controller.limits",
          "expected one map of limits per joint (" + std::to_string(n) + "), got " +
              std::to_string(limits.size()));
  }
  for (std::size_t i = 0; i < un && i < limits.size(); ++i) {
    cfg.joints[i].limits = limits[i];
    if (!(limits[i].min_position_rad < limits[i].max_position_rad)) {
      error(ctx, "controller.limits[" + std::to_string(i) + "].max_position_rad",
            "must be greater than min_position_rad");
    }
  }
  if (GainSchedule gs; !ok(gs.configure(cfg.controller.schedule))) {
    error(ctx, "controller.schedule.cap", "the cap must be >= beta(0) of the schedule");
  }

  // The robust variant: the filter below Nyquist; the gain bound needs a known plant.
  const RobustConfig& rb = cfg.controller.robust;
  if (rb.enabled && rb.q_filter && !(rb.q_filter_cutoff_hz < 0.5 * cfg.task.rate_hz)) {
    error(ctx, "controller.robust.q_filter_cutoff_hz",
          "must be below half the tick rate (" + g(0.5 * cfg.task.rate_hz) + " Hz)");
  }
  // The arm's gravity model (issue 14): named on a real arm, else the plant's; the model's
  // joints must be the file's. Resolved here so that every user (preload, safe stop, return
  // move, the gain bound's nominal arm) reads one value.
  const BackendConfig& be = cfg.backend;
  TaskConfig& task = cfg.task;
  const bool real_arm = cfg.real_arm_backend();
  if (!task.gravity_model_given && real_arm) {
    // Located at the task section: the key is missing.
    error(ctx, "task.gravity_model",
          "missing required key on a real arm (cia402, virtual_drives false): the holding "
          "torque of the preload, the safe stop and the return move comes from it, and a wrong "
          "model is a wrong torque; name it: serial-arm-paper (the paper's two-link arm) or none "
          "(zero torque)");
  } else if (!task.gravity_model_given) {
    task.gravity_model = be.plant == PlantModel::kSerialArm ? GravityModelKind::kSerialArmPaper
                                                          : GravityModelKind::kNone;
  }
  const bool paper_arm = task.gravity_model == GravityModelKind::kSerialArmPaper;
  if (task.gravity_model_given && paper_arm && n != 2) {
    error(ctx, "task.gravity_model",
          "serial-arm-paper is a 2-joint model, the file lists " + std::to_string(n) + " joints");
  } else if (task.gravity_model_given && paper_arm && be.kind != BackendKind::kCia402 &&
             be.plant != PlantModel::kSerialArm) {
    error(ctx, "task.gravity_model",
          std::string("serial-arm-paper is not the ") + to_string(be.plant) + " plant's gravity");
  }
  // The nominal inertia of the gain bound is the paper arm's: the serial-arm plant, or drives
  // whose arm the file says is the paper's (gravity_model: serial-arm-paper).
  const bool nominal_known = be.kind == BackendKind::kCia402
                                 ? paper_arm && n == 2
                                 : be.plant == PlantModel::kSerialArm;
  if (rb.enabled && rb.gain_bound != GainBoundMode::kOff && !nominal_known) {
    // Located at gain_bound, or at the section when the default (cap) applies.
    error(ctx, "controller.robust.gain_bound",
          "the gain bound needs the nominal inertia model, which this build has for the "
          "paper's serial arm only (plant serial-arm, or drives with task.gravity_model: "
          "serial-arm-paper); set gain_bound: off and bound beta with controller.schedule.cap");
  }

  // Node ids: required on drives, unique wherever given.
  for (std::size_t i = 0; i < un; ++i) {
    const std::string p = "joints[" + std::to_string(i) + "]";
    const JointConfig& j = cfg.joints[i];
    if (cfg.backend.kind == BackendKind::kCia402) {
      if (j.node_id == 0)
        error(ctx, p + ".node_id", "missing required key (a cia402 drive needs one)");
      if (j.encoder_counts_per_rev == 0) {
        error(ctx, p + ".encoder_counts_per_rev", "missing required key (needed to scale 0x6064)");
      }
      if (j.motor_rated_torque_Nm == 0.0) {
        error(ctx, p + ".motor_rated_torque_Nm", "missing required key (needed to scale 0x6071)");
      }
      if (!std::isfinite(j.max_torque_Nm)) {
        error(ctx, p + ".max_torque_Nm", "a drive needs a finite torque limit (0x6072)");
      }
    }
    if (cfg.backend.kind == BackendKind::kCia402 && j.node_id != 0 &&
        j.node_id == cfg.backend.bus.master_node_id) {
      error(
          ctx, p + ".node_id",
          "node id " + std::to_string(j.node_id) + " is the master's (backend.bus.master_node_id)");
    }
    for (std::size_t k = 0; k < i && j.node_id != 0; ++k) {
      if (cfg.joints[k].node_id == j.node_id) {
        error(ctx, p + ".node_id",
              "duplicate node id " + std::to_string(j.node_id) + " (also used by joints[" +
                  std::to_string(k) + "])");
      }
    }
  }

  // Between iterations (assumption A2): the simulated reset, or a return move on a real arm.
  BetweenIterationsConfig& bi = cfg.task.between_iterations;
  const bool cia = cfg.backend.kind == BackendKind::kCia402;
  const std::string bi_mode = "task.between_iterations.mode";
  if (bi.mode == BetweenIterations::kReset && cia && !cfg.backend.virtual_drives) {
    // Located at the mode when given, else at the task section (reset is the default).
    error(ctx, bi_mode,
          "reset (the default) writes the virtual drives' simulation-reset object 0x2F00, which "
          "a real drive does not have (the SDO aborts and the run stops before iteration 0): on "
          "a real arm set mode: return-move with task.run_up_s > 0; against `aslpd plant "
          "--protocol cia402` say so with backend.virtual_drives: true");
  }
  if (bi.mode == BetweenIterations::kReturnMove) {
    if (!(cfg.task.run_up_s > 0.0)) {
      error(ctx, bi_mode,
            "return-move needs a task that starts at rest: give task.run_up_s > 0 (the paper's "
            "sinusoid starts at 3 rad/s)");
    }
    if (cfg.backend.kind == BackendKind::kSimCan) {
      error(ctx, bi_mode,
            "the sim-can virtual plant is reset every iteration: return-move is for the "
            "cia402 backend (and in-process, to rehearse it)");
    }
    if (cfg.backend.kind == BackendKind::kInProcess &&
        cfg.backend.plant != PlantModel::kSerialArm) {
      error(ctx, bi_mode, "in-process, return-move is for the serial-arm plant");
    }
    if (bi.gravity_compensation && !paper_arm) {
      error(ctx, "task.between_iterations.gravity_compensation",
            "needs a gravity model, and task.gravity_model is none (zero everywhere): set "
            "gravity_compensation: false (the learned hold torque) or name the arm's model");
    }
    const std::string bi_path = "task.between_iterations.";
    struct List {
      const char* key;
      std::vector<double>* values;
      const double* paper_arm;
    };
    for (const List& l : {List{"kp_Nm_per_rad", &bi.kp_Nm_per_rad, kReturnMoveKp_Nm_per_rad},
                          List{"kd_Nm_s_per_rad", &bi.kd_Nm_s_per_rad, kReturnMoveKd_Nm_s_per_rad},
                          List{"max_torque_Nm", &bi.max_torque_Nm, kReturnMoveMaxTorque_Nm}}) {
      if (l.values->empty() && n == 2) {
        l.values->assign(l.paper_arm, l.paper_arm + 2);  // the paper arm's, as reproduce serial
      } else if (l.values->empty()) {
        error(ctx, bi_path + l.key,
              "missing required key: one value per joint (defaults exist for the paper's "
              "two-link arm only)");
      } else if (l.values->size() != un) {
        error(ctx, bi_path + l.key,
              "expected one value per joint (" + std::to_string(n) + "), got " +
                  std::to_string(l.values->size()));
      }
    }
    for (std::size_t i = 0; i < un && i < bi.max_torque_Nm.size(); ++i) {
      if (bi.max_torque_Nm[i] > cfg.joints[i].max_torque_Nm) {
        error(ctx, bi_path + "max_torque_Nm[" + std::to_string(i) + "]",
              "exceeds joints[" + std::to_string(i) + "].max_torque_Nm (" +
                  g(cfg.joints[i].max_torque_Nm) +
                  " N m): a drive refuses a larger command and the move would fault");
      }
    }
    if (!(bi.timeout_s > bi.settle_s)) {
      error(ctx, bi_path + "timeout_s",
            "must be longer than settle_s (" + g(bi.settle_s) +
                " s): the arm could never settle in time");
    }
  }

  // Brakes under the master's control: it sends no RPDO while it waits for a brake to act, so
  // the wait must end before the drive's RPDO deadline monitor (0x1400:5) fires.
  for (std::size_t i = 0; cia && i < un; ++i) {
    const JointConfig& j = cfg.joints[i];
    if (!j.brake_control) continue;
    for (auto [key, value] :
         {std::pair{"release_s", j.brake_release_s}, {"apply_s", j.brake_apply_s}}) {
      if (!(value < cfg.backend.bus.rpdo_timeout_s)) {
        error(ctx, "joints[" + std::to_string(i) + "].brake." + key,
              "must be shorter than backend.bus.rpdo_timeout_s (" +
                  g(cfg.backend.bus.rpdo_timeout_s) +
                  " s): no RPDO is sent while the master waits for the brake, and the drive's "
                  "deadline monitor would fault it");
      }
    }
  }

  // The master notices a silent drive before the other drives' deadline monitors fire.
  if (cfg.backend.kind == BackendKind::kCia402 &&
      !(cfg.backend.bus.tpdo_timeout_s < cfg.backend.bus.rpdo_timeout_s)) {
    error(ctx, "backend.bus.tpdo_timeout_s",
          "must be shorter than backend.bus.rpdo_timeout_s (" + g(cfg.backend.bus.rpdo_timeout_s) +
              " s), so the master detects a silent drive before the drives stop on their own");
  }

  // References and the plant they need.
  const ReferenceKind ref = cfg.task.reference;
  if (ref == ReferenceKind::kFiveBarAbc && simulated && cfg.backend.plant != PlantModel::kFiveBar) {
    error(ctx, "task.reference.kind", "fivebar-abc needs backend.plant: fivebar");
  }
  if (ref == ReferenceKind::kPaperSerial && n != 2) {
    error(ctx, "task.reference.kind", "paper-serial is a 2-joint reference");
  }
  if (ref == ReferenceKind::kTrajectoryFile) {
    std::vector<Diagnostic> tdiag;
    if (!load_trajectory_csv(cfg.task.trajectory, n, res.trajectory, tdiag)) {
      const auto [line, col] = ctx.locate("task.reference.file");
      ctx.error_at(line, col, "task.reference.file",
                   "the trajectory file " + cfg.task.trajectory.path + " is refused (see below)");
    }
    for (Diagnostic& d : tdiag) res.diagnostics.push_back(std::move(d));
    if (res.trajectory.rows() == 0) return;
  }

  check_hardware_schedule(ctx, res);

  // Feedforward capacity: one bank holds tf * rate ticks.
  const double ticks = std::round(task_duration_s(res) * cfg.task.rate_hz);
  if (ticks > static_cast<double>(cfg.controller.feedforward_capacity_ticks)) {
    error(ctx, "task.rate_hz",
          f0(ticks) + " ticks per iteration (duration x rate) exceed" +
              " controller.feedforward_capacity_ticks = " +
              std::to_string(cfg.controller.feedforward_capacity_ticks));
  }
  // The bus: bits per cycle at the rate must stay under max_load of the bitrate.
  const double bits = bus_bits_per_cycle(cfg);
  if (bits > 0.0 && cfg.backend.bus.bitrate_bit_s > 0.0) {
    const double load = bits * cfg.task.rate_hz / cfg.backend.bus.bitrate_bit_s;
    if (load > cfg.backend.bus.max_load) {
      const double max_rate = cfg.backend.bus.max_load * cfg.backend.bus.bitrate_bit_s / bits;
      error(ctx, "task.rate_hz",
            "rate too high for the bus: " + f0(bits) +
                " bits per cycle (worst-case stuffing) need " + f0(100.0 * load) + " % of " +
                f0(cfg.backend.bus.bitrate_bit_s) +
                " bit/s; backend.bus.max_load = " + g(cfg.backend.bus.max_load) +
                " allows at most " + f0(std::floor(max_rate)) + " Hz");
    }
  }
  for (std::size_t i = 0; i < cfg.logging.trace_iterations.size(); ++i) {
    if (cfg.logging.trace_iterations[i] >= cfg.task.iterations) {
      error(ctx, "logging.trace_iterations[" + std::to_string(i) + "]",
            "iteration " + std::to_string(cfg.logging.trace_iterations[i]) +
                " is not run (task.iterations = " + std::to_string(cfg.task.iterations) + ")");
    }
  }
  if (!cfg.profile.path.empty() && cfg.profile.ramp_in_s > task_duration_s(res)) {
    error(ctx, "profile.ramp_in_s",
          "must not exceed the task duration (" + g(task_duration_s(res)) + " s)");
  }
  if (cia) check_eds(ctx, cfg);
}

}  // namespace detail
}  // namespace aslpd::config
