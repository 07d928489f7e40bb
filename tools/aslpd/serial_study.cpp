#include "serial_study.hpp"

#include <cmath>
#include <cstdio>

#include "serial_arm_gravity.hpp"

namespace aslpd::tools {

ControllerConfig paper_serial_controller(double period_s, bool feedforward) {
  ControllerConfig c{};
  c.joints = 2;
  c.kp0.resize(2);
  c.kd0.resize(2);
  c.kp0 << 20.0, 10.0;
  c.kd0 << 20.0, 10.0;
  c.schedule.kind = ScheduleKind::kPaper;
  c.period_s = period_s;
  c.feedforward_enabled = feedforward;
  for (int i = 0; i < 2; ++i) {
    // Guards for a simulated arm: far outside the paper's run (peak torques
    // ~ 100 / 25 N m, |e| < 1.7 rad, |q'| < 5 rad/s) so they never shape it,
    // tight enough to stop a diverging run before it is numerically absurd.
    c.limits[i].max_torque_Nm = 2000.0;
    c.limits[i].max_abs_error_rad = 3.0;
    c.limits[i].max_abs_velocity_rad_s = 50.0;
  }
  return c;
}

cia402::Cia402Config paper_cia402_config() {
  cia402::Cia402Config c{};
  c.drives = 2;
  // Watchdogs generous for the software-emulated VM under load (a first HIL run with 0.5 s
  // RPDO event timers saw drives stop during a host-load stall); real drives want tighter.
  c.rpdo_timeout_s = 2.0;
  c.tpdo_timeout_s = 1.0;
  c.master_heartbeat_timeout_s = 3.0;
  // The virtual drives (sim/virtual_drives) have the simulation-reset object 0x2F00; a real
  // drive has not, so the HAL's default is off and only this configuration opts in.
  c.simulation_reset = true;
  // SYNC-locked virtual drives: the lockstep (no TPDO window, no held cycle between
  // iterations), so that this run equals the in-process twin whatever the host's speed.
  c.lockstep_tpdo_wait = true;
  for (int i = 0; i < 2; ++i) {
    cia402::DriveConfig& d = c.drive[i];
    d.node_id = static_cast<std::uint8_t>(i + 1);
    d.scale = cia402::JointScale{};  // 2^20 increments, increments/s, gear 1, 200 N m rated
    d.max_torque_Nm = 1000.0;        // 5000 per mille: far outside the paper's run
    d.max_velocity_rad_s = 50.0;
    d.min_position_rad = -50.0;
    d.max_position_rad = 50.0;
    d.heartbeat_timeout_s = 3.0;
  }
  return c;
}

sim::SensorModel cia402_equivalent_sensor(const cia402::Cia402Config& c) {
  sim::SensorModel m{};
  const cia402::JointScale& s = c.drive[0].scale;
  m.encoder_counts_per_rev = s.increments_per_rev * s.gear_ratio;
  m.torque_lsb_Nm = s.torque_lsb_Nm();
  m.velocity_lsb_rad_s = s.velocity_lsb_rad_s();
  return m;
}

ReturnMoveSpec return_move_spec(const SerialStudyConfig& cfg) {
  ReturnMoveSpec s{};
  s.gravity = cfg.return_gravity;
  s.max_velocity_rad_s = cfg.return_max_velocity_rad_s;
  s.max_acceleration_rad_s2 = cfg.return_max_acceleration_rad_s2;
  s.position_tolerance_rad = cfg.return_position_tolerance_rad;
  s.velocity_tolerance_rad_s = cfg.return_velocity_tolerance_rad_s;
  s.settle_s = cfg.return_settle_s;
  s.timeout_s = cfg.return_timeout_s;
  s.max_error_rad = cfg.return_max_error_rad;
  s.kp_Nm_per_rad = cfg.return_kp_Nm_per_rad;
  s.kd_Nm_s_per_rad = cfg.return_kd_Nm_s_per_rad;
  s.max_torque_Nm = cfg.return_max_torque_Nm;
  return s;
}

void SerialArmInertia::inertia(const JointVector& q_rad, JointMatrix& d_kgm2) const {
  const Eigen::Matrix2d d = model_.inertia(Eigen::Vector2d(q_rad(0), q_rad(1)));
  d_kgm2 = d;
}

std::string SerialStudy::configure(const SerialStudyConfig& cfg) {
  bus_unavailable_ = false;
  if (cfg.iterations < 1) return "iterations must be >= 1";
  if (!(cfg.rate_hz > 0.0) || !std::isfinite(cfg.rate_hz)) return "rate must be > 0";
  if (!std::isfinite(cfg.disturbance)) return "disturbance must be finite";
  cfg_ = cfg;
  SinusoidReference::make_paper_serial(reference_);
  task_ = &reference_;
  if (cfg.run_up_s != 0.0 || cfg.run_out_s != 0.0) {
    if (!ok(extended_.configure(reference_, cfg.run_up_s, cfg.run_out_s))) {
      return "run-up / run-out durations must be >= 0 and finite";
    }
    task_ = &extended_;
  }
  if (cfg.return_move && cfg.backend == Backend::kSimCan) {
    return "the sim-can backend resets its plant every iteration: the return move is for the "
           "in-process and cia402 backends";
  }
  if (cfg.return_move && !(cfg.run_up_s > 0.0)) {
    return "the return move needs a task that starts at rest: give a run-up (the paper's "
           "sinusoid starts at 3 rad/s)";
  }
  // The loop's model of the arm's gravity (the nominal parameters): the drives' preload at
  // enable and the return move's compensation.
  gravity_ = std::make_unique<SerialArmGravity>(sim::SerialArmParams{});
  sim::SerialArmParams p{};
  p.disturbance_scale = cfg.disturbance;
  BackendSpec spec{};
  spec.backend = cfg.backend;
  spec.iface = cfg.iface;
  spec.sensor = cfg.sensor;
  spec.actuation_delay_ticks = cfg.actuation_delay_ticks;
  spec.sim_can.joints = 2;
  spec.sim_can.robot = simproto::Robot::kSerialArm;
  spec.sim_can.disturbance = cfg.disturbance;
  spec.sim_can.substeps = cfg.substeps;
  spec.sim_can.reply_timeout_s = cfg.reply_timeout_s;
  spec.cia402 = cfg.cia402;
  spec.cia402_bus = cfg.cia402_bus;
  spec.gravity = gravity_.get();  // the drives' power stage comes on holding the arm
  // A real arm: the return move brings it back; no reset (in-process), no simulator-only
  // reset object (cia402).
  spec.real_arm = cfg.return_move;
  backend_.close();  // before the plant it may refer to is replaced
  if (cfg.backend == Backend::kInProcess) {
    plant_ = std::make_unique<sim::SerialArmPlant>(p, cfg.substeps);
  }
  if (std::string err = backend_.open(spec, plant_.get()); !err.empty()) {
    bus_unavailable_ = backend_.bus_unavailable();
    return err;
  }
  cfg_.actuation_delay_ticks = backend_.delay_ticks();
  hal::Hal* active_hal = &backend_.hal();

  const double period_s = 1.0 / cfg.rate_hz;
  ControllerConfig cc = paper_serial_controller(period_s, cfg.feedforward);
  cc.schedule.cap = cfg.beta_cap;
  // The bound is always computed (and printed); it is applied when robust.
  GainBoundConfig gb{};
  gb.period_s = period_s;
  gb.delay_ticks = cfg_.actuation_delay_ticks;
  gb.safety_factor = cfg.bound_safety;
  const SerialArmInertia nominal(sim::SerialArmParams{});
  if (const Code c = compute_gain_bound(gb, cc.kd0, *task_, nominal, bound_); !ok(c)) {
    return std::string("gain bound: ") + to_string(c);
  }
  capped_ = false;
  cap_ = cc.schedule.cap;
  if (cfg.robust) {
    if (const Code c = apply_gain_bound(cc.schedule, bound_.beta_max, cfg.iterations,
                                        GainBoundPolicy::kCap, capped_);
        !ok(c)) {
      return std::string("gain bound: ") + to_string(c);
    }
    cap_ = cc.schedule.cap;
    cc.learn_from_tick = cfg_.actuation_delay_ticks > 0 ? cfg_.actuation_delay_ticks + 1 : 0;
  }
  // Feedforward capacity for the whole task (run-up and run-out included).
  const auto ticks = static_cast<std::size_t>(std::llround(task_->duration_s() * cfg.rate_hz));
  constexpr int kBanks = 2;
  store_storage_.assign(FeedforwardStore::required_doubles(ticks, 2, kBanks), 0.0);
  if (const Code c = controller_.configure(cc, store_storage_, ticks, kBanks); !ok(c)) {
    return std::string("controller: ") + to_string(c);
  }
  ExecutiveConfig ec{};
  ec.rate_hz = cfg.rate_hz;
  ec.pacing = cfg.pacing;
  ec.max_overruns = cfg.max_overruns;
  if (const Code c = executive_.configure(controller_, *task_, *active_hal, cfg.clock, ec); !ok(c)) {
    std::string err = backend_.describe_configure_failure(c);
    bus_unavailable_ = backend_.bus_unavailable();
    return err;
  }
  if (const Code c = active_hal->activate(); !ok(c)) {
    std::string err = backend_.describe_activate_failure(c);
    bus_unavailable_ = backend_.bus_unavailable();
    return err;
  }
  if (cfg.return_move) {
    if (std::string err = configure_return_move(return_move_spec(cfg), 2, cfg.rate_hz,
                                                gravity_.get(), return_move_, executive_);
        !err.empty()) {
      return err;
    }
  }
  executive_.set_supervisor(nullptr);
  if (cfg.robust) {
    LearningConfig lc = cfg.learning;
    lc.q_filter_enabled = cfg.q_filter;
    supervisor_scratch_.assign(LearningSupervisor::required_scratch(lc, ticks, 2, cfg.rate_hz),
                               0.0);
    if (const Code c = supervisor_.configure(lc, 2, cfg.rate_hz, ticks, supervisor_scratch_);
        !ok(c)) {
      return std::string("learning: ") + to_string(c);
    }
    supervisor_.apply_freeze(controller_);
    executive_.set_supervisor(&supervisor_);
  }

  traces_.clear();
  for (int it : cfg.trace_iterations) {
    if (it < 0 || it >= cfg.iterations) continue;
    Trace t;
    t.iteration = it;
    // Touch the buffer now (resize writes it) so the loop takes no page faults.
    t.rows.resize(ticks);
    t.rows.clear();
    traces_.push_back(std::move(t));
  }
  return {};
}

IterationReport SerialStudy::run_iteration(int iteration) {
  active_trace_ = nullptr;
  for (Trace& t : traces_) {
    if (t.iteration == iteration) {
      t.rows.clear();  // keeps capacity: no allocation
      active_trace_ = &t;
    }
  }
  return executive_.run_iteration(iteration, this);
}

void SerialStudy::on_tick(const TickRecord& r) {
  if (active_trace_ == nullptr || active_trace_->rows.size() == active_trace_->rows.capacity()) {
    return;
  }
  TraceRow row{};
  row.t_s = r.t_s;
  for (int i = 0; i < 2; ++i) {
    row.q_d_rad[i] = r.ref->q_rad(i);
    row.q_rad[i] = r.state->q_rad(i);
    row.qdot_d_rad_s[i] = r.ref->qdot_rad_s(i);
    row.qdot_rad_s[i] = r.state->qdot_rad_s(i);
    row.e_rad[i] = r.out->e_rad(i);
    row.edot_rad_s[i] = r.out->edot_rad_s(i);
    row.torque_Nm[i] = r.out->torque_Nm(i);
  }
  active_trace_->rows.push_back(row);
}

bool write_iterations_csv(const std::string& path, const std::vector<IterationReport>& reports) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return false;
  std::fprintf(f, "iteration,joint,max_abs_e_rad,max_abs_edot_rad_s,rms_e_rad\n");
  for (const IterationReport& r : reports) {
    for (int i = 0; i < r.metrics.joints; ++i) {
      std::fprintf(f, "%d,%d,%.9g,%.9g,%.9g\n", r.iteration, i + 1, r.metrics.max_abs_e_rad[i],
                   r.metrics.max_abs_edot_rad_s[i], r.metrics.rms_e_rad(i));
    }
  }
  return std::fclose(f) == 0;
}

bool write_trace_csv(const std::string& path, const Trace& t) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return false;
  std::fprintf(f,
               "t_s,q_d1_rad,q_d2_rad,q1_rad,q2_rad,qdot_d1_rad_s,qdot_d2_rad_s,qdot1_rad_s,"
               "qdot2_rad_s,e1_rad,e2_rad,edot1_rad_s,edot2_rad_s,torque1_Nm,torque2_Nm\n");
  for (const auto& r : t.rows) {
    std::fprintf(f, "%.6f,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n",
                 r.t_s, r.q_d_rad[0], r.q_d_rad[1], r.q_rad[0], r.q_rad[1], r.qdot_d_rad_s[0],
                 r.qdot_d_rad_s[1], r.qdot_rad_s[0], r.qdot_rad_s[1], r.e_rad[0], r.e_rad[1],
                 r.edot_rad_s[0], r.edot_rad_s[1], r.torque_Nm[0], r.torque_Nm[1]);
  }
  return std::fclose(f) == 0;
}

}  // namespace aslpd::tools
