#include "fivebar_study.hpp"

#include <cmath>
#include <cstdio>
#include <limits>

namespace aslpd::tools {

void FiveBarReference::sample(double t_s, ReferenceSample& out) const {
  out.q_rad.resize(2);
  out.qdot_rad_s.resize(2);
  out.qddot_rad_s2.resize(2);
  Eigen::Vector2d q = Eigen::Vector2d::Zero();
  Eigen::Vector2d qd = Eigen::Vector2d::Zero();
  Eigen::Vector2d qdd = Eigen::Vector2d::Zero();
  if (!traj_.sample(t_s, q, qd, qdd)) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    q.setConstant(nan);
    qd.setConstant(nan);
    qdd.setConstant(nan);
  }
  for (int i = 0; i < 2; ++i) {
    out.q_rad(i) = q(i);
    out.qdot_rad_s(i) = qd(i);
    out.qddot_rad_s2(i) = qdd(i);
  }
}

std::string describe_refusal(const sim::TrajectoryRefusal& r, double bound) {
  char buf[320];
  if (r.kind == sim::FiveBarSingularity::unreachable) {
    std::snprintf(buf, sizeof buf,
                  "five-bar reference refused: end effector out of reach at t = %.4f s, "
                  "x = (%.4f, %.4f) m",
                  r.t_s, r.x_m.x(), r.x_m.y());
  } else {
    std::snprintf(buf, sizeof buf,
                  "five-bar reference refused at t = %.4f s: too near a singularity, %s "
                  "(condition number %.3g > bound %.3g); x = (%.4f, %.4f) m, "
                  "q = (%.4f, %.4f) rad, passive = (%.4f, %.4f) rad",
                  r.t_s, sim::to_string(r.kind), r.condition, bound, r.x_m.x(), r.x_m.y(),
                  r.pose.q_rad.x(), r.pose.q_rad.y(), r.pose.passive_rad.x(),
                  r.pose.passive_rad.y());
  }
  return buf;
}

ControllerConfig paper_fivebar_controller(double period_s, bool feedforward) {
  ControllerConfig c{};
  c.joints = 2;
  c.kp0.resize(2);
  c.kd0.resize(2);
  c.kp0 << 20.0, 20.0;
  c.kd0 << 12.0, 12.0;
  c.schedule.kind = ScheduleKind::kPaper;
  c.period_s = period_s;
  c.feedforward_enabled = feedforward;
  for (int i = 0; i < 2; ++i) {
    // Guards for a simulated mechanism: far outside the paper's run (peak
    // torques ~ 20 N m, |e| < 0.4 rad, |q'| < 5 rad/s) so they never shape it,
    // tight enough to stop a diverging run before the loop tears apart.
    c.limits[i].max_torque_Nm = 2000.0;
    c.limits[i].max_abs_error_rad = 1.5;
    c.limits[i].max_abs_velocity_rad_s = 50.0;
  }
  return c;
}

std::string FiveBarStudy::configure(const FiveBarStudyConfig& cfg) {
  if (cfg.iterations < 1) return "iterations must be >= 1";
  if (!(cfg.rate_hz > 0.0) || !std::isfinite(cfg.rate_hz)) return "rate must be > 0";
  if (!(cfg.singularity_bound > 1.0)) return "singularity bound must be > 1";
  if (std::abs(cfg.elbow1) != 1 || std::abs(cfg.elbow2) != 1) return "elbow signs must be +1 or -1";
  cfg_ = cfg;
  params_ = sim::table2_params(cfg.reading);
  params_.gravity = cfg.gravity;
  params_.elbow1 = cfg.elbow1;
  params_.elbow2 = cfg.elbow2;

  sim::AbcTask task{};
  task.via = cfg.via;
  task.profile = cfg.profile;
  sim::SepticPath path;
  if (!sim::make_abc_path(task, path)) return "A->B->C path: malformed task";
  reference_ = std::make_unique<FiveBarReference>(params_, path);
  const sim::FiveBarTrajectory& traj = reference_->trajectory();
  // Refuse before anything moves: near a singularity the reduced dynamics
  // blow up (type II) or the actuated chain cannot follow (type I).
  if (const auto refusal = traj.check_trajectory(cfg.singularity_bound); refusal) {
    return describe_refusal(*refusal, cfg.singularity_bound);
  }
  worst_ = traj.worst_conditioning();
  // The forward kinematics of the plant must close in the assembly the
  // reference's working mode has at A (docs/fivebar.md: sign of sin(phi3 - phi2)).
  sim::FiveBarPose start{};
  Eigen::Vector2d qd0 = Eigen::Vector2d::Zero();
  Eigen::Vector2d qdd0 = Eigen::Vector2d::Zero();
  if (!traj.sample(0.0, start, qd0, qdd0)) return "A->B->C path: start out of reach";
  params_.assembly = std::sin(start.passive_rad.y() - start.passive_rad.x()) >= 0.0 ? +1 : -1;

  plant_ = std::make_unique<sim::FiveBarPlant>(params_, cfg.substeps);
  hal_ = std::make_unique<hal::InProcessHal>(*plant_, cfg.actuation_delay_ticks);

  const double period_s = 1.0 / cfg.rate_hz;
  const auto ticks = static_cast<std::size_t>(std::llround(reference_->duration_s() * cfg.rate_hz));
  constexpr int kBanks = 2;
  store_storage_.assign(FeedforwardStore::required_doubles(ticks, 2, kBanks), 0.0);
  if (const Code c = controller_.configure(paper_fivebar_controller(period_s, cfg.feedforward),
                                           store_storage_, ticks, kBanks);
      !ok(c)) {
    return std::string("controller: ") + to_string(c);
  }
  ExecutiveConfig ec{};
  ec.rate_hz = cfg.rate_hz;
  if (const Code c = executive_.configure(controller_, *reference_, *hal_, nullptr, ec); !ok(c)) {
    return std::string("executive: ") + to_string(c);
  }
  if (const Code c = hal_->activate(); !ok(c)) return std::string("hal: ") + to_string(c);

  traces_.clear();
  for (int it : cfg.trace_iterations) {
    if (it < 0 || it >= cfg.iterations || trace(it) != nullptr) continue;
    Trace t;
    t.iteration = it;
    // Touch the buffer now (resize writes it) so the loop takes no page faults.
    t.rows.resize(ticks);
    t.rows.clear();
    traces_.push_back(std::move(t));
  }
  return {};
}

const Trace* FiveBarStudy::trace(int iteration) const {
  for (const Trace& t : traces_) {
    if (t.iteration == iteration) return &t;
  }
  return nullptr;
}

IterationReport FiveBarStudy::run_iteration(int iteration) {
  active_trace_ = nullptr;
  for (Trace& t : traces_) {
    if (t.iteration == iteration) {
      t.rows.clear();  // keeps capacity: no allocation
      active_trace_ = &t;
    }
  }
  IterationReport rep = executive_.run_iteration(iteration, this);
  // A plant that could not close its loop froze its state; the executive saw
  // only a stuck arm. Report it as a device fault rather than as tracking data.
  if (ok(rep.result) && !plant_->healthy()) {
    rep.result = Code::kHalDeviceFault;
    rep.fault = FaultDetail{Code::kHalDeviceFault, rep.ticks_run, -1, 0.0};
  }
  return rep;
}

void FiveBarStudy::on_tick(const TickRecord& r) {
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

double torque_rms_difference_Nm(const Trace& a, const Trace& b, int joint) {
  if (a.rows.empty() || a.rows.size() != b.rows.size()) return std::nan("");
  double sum = 0.0;
  for (std::size_t k = 0; k < a.rows.size(); ++k) {
    const double d = a.rows[k].torque_Nm[joint] - b.rows[k].torque_Nm[joint];
    sum += d * d;
  }
  return std::sqrt(sum / static_cast<double>(a.rows.size()));
}

double torque_rms_Nm(const Trace& t, int joint) {
  if (t.rows.empty()) return std::nan("");
  double sum = 0.0;
  for (const TraceRow& r : t.rows) sum += r.torque_Nm[joint] * r.torque_Nm[joint];
  return std::sqrt(sum / static_cast<double>(t.rows.size()));
}

}  // namespace aslpd::tools
