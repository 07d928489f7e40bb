#include "backend_study.hpp"

namespace aslpd::tools {

const char* to_string(Backend b) {
  switch (b) {
    case Backend::kInProcess:
      return "in-process";
    case Backend::kSimCan:
      return "sim-can";
    case Backend::kCia402:
      return "cia402";
  }
  return "?";
}

namespace {

bool has_sensor_model(const sim::SensorModel& n) {
  return n.sigma_q_rad != 0.0 || n.sigma_qdot_rad_s != 0.0 || n.encoder_counts_per_rev != 0.0 ||
         n.torque_lsb_Nm != 0.0 || n.velocity_lsb_rad_s != 0.0;
}

}  // namespace

void BackendHolder::close() {
  // Users before what they use: each HAL holds a reference to its bus or plant.
  active_ = nullptr;
  cia_hal_.reset();
  cia_bus_.reset();
  sim_hal_.reset();
  io_.reset();
  inproc_.reset();
  measured_.reset();
}

std::string BackendHolder::open(const BackendSpec& spec, sim::Plant* plant) {
  close();
  bus_unavailable_ = false;
  spec_ = spec;
  delay_ticks_ = 0;
  switch (spec.backend) {
    case Backend::kInProcess:
      if (plant == nullptr) return "the in-process backend needs a plant";
      measured_ = std::make_unique<sim::MeasuredPlant>(*plant, spec.sensor);
      inproc_ = std::make_unique<hal::InProcessHal>(*measured_, spec.actuation_delay_ticks);
      delay_ticks_ = spec.actuation_delay_ticks;
      active_ = inproc_.get();
      if (spec.real_arm) {
        // Never reset: the plant starts at rest where it was made (both links horizontal),
        // held there by the holding torque, as the drives' preload holds a real arm.
        inproc_->set_reset_on_prepare(false);
        const int n = plant->dof();
        JointVector q(n), hold(n);
        q.setZero();
        hold.setZero();
        if (spec.gravity != nullptr) {
          if (spec.gravity->joints() != n)
            return "the gravity model does not fit the plant's joints";
          spec.gravity->holding_torque(q, hold);
        }
        inproc_->set_hold_torque(hold);
      }
      return {};
    case Backend::kSimCan: {
      // The sim protocol is zero-order hold with the plant's own ideal sensors.
      if (spec.actuation_delay_ticks != 0 || has_sensor_model(spec.sensor)) {
        return "the sim-can backend has no actuation delay or sensor noise (use the in-process "
               "backend for those)";
      }
      io_ = std::make_unique<socketcan::SocketCanBus>();
      socketcan::OpenText text{};
      if (io_->open(spec.iface.c_str(), hal::sim_socket_options(hal::SimSide::kController), &text) !=
          socketcan::Status::kOk) {
        bus_unavailable_ = true;
        return std::string("CAN: ") + text.c_str();
      }
      sim_hal_ = std::make_unique<hal::SimCanHal>(*io_, spec.sim_can);
      active_ = sim_hal_.get();
      return {};
    }
    case Backend::kCia402: {
      // Synchronous PDOs: the delay of one period is the drives', not an option.
      if (spec.actuation_delay_ticks > 1 || has_sensor_model(spec.sensor)) {
        return "the cia402 backend has its one-period delay and the drives' resolutions built "
               "in (use the in-process backend for other delays and noise)";
      }
      delay_ticks_ = 1;
      hal::CanBus* bus = spec.cia402_bus;
      if (bus == nullptr) {
        cia_bus_ = std::make_unique<socketcan::SocketCanBus>();
        socketcan::OpenText text{};
        if (cia_bus_->open(spec.iface.c_str(), cia402::socket_options(cia402::SocketSide::kMaster), &text) !=
            socketcan::Status::kOk) {
          bus_unavailable_ = true;
          return std::string("CAN: ") + text.c_str();
        }
        bus = cia_bus_.get();
      }
      cia402::Cia402Config cc = spec.cia402;
      // A real drive has no simulation-reset object: the return move brings the arm back.
      if (spec.real_arm) cc.simulation_reset = false;
      cia_hal_ = std::make_unique<cia402::Cia402Hal>(*bus, cc);
      if (spec.gravity != nullptr) cia_hal_->set_gravity_model(spec.gravity);
      active_ = cia_hal_.get();
      return {};
    }
  }
  return "unknown backend";
}

std::string configure_return_move(const ReturnMoveSpec& spec, int joints, double rate_hz,
                                  const hal::GravityModel* gravity, ReturnMove& move,
                                  TickExecutive& executive) {
  const auto n = static_cast<std::size_t>(joints);
  if (spec.kp_Nm_per_rad.size() != n || spec.kd_Nm_s_per_rad.size() != n ||
      spec.max_torque_Nm.size() != n) {
    return "return move: expected one gain and torque bound per joint (" + std::to_string(joints) +
           ")";
  }
  ReturnMoveConfig rc{};
  rc.joints = joints;
  rc.kp_Nm_rad.resize(joints);
  rc.kd_Nms_rad.resize(joints);
  rc.max_torque_Nm.resize(joints);
  for (int i = 0; i < joints; ++i) {
    const auto u = static_cast<std::size_t>(i);
    rc.kp_Nm_rad(i) = spec.kp_Nm_per_rad[u];
    rc.kd_Nms_rad(i) = spec.kd_Nm_s_per_rad[u];
    rc.max_torque_Nm(i) = spec.max_torque_Nm[u];
  }
  rc.max_velocity_rad_s.setConstant(joints, spec.max_velocity_rad_s);
  rc.max_acceleration_rad_s2.setConstant(joints, spec.max_acceleration_rad_s2);
  rc.position_tolerance_rad = spec.position_tolerance_rad;
  rc.velocity_tolerance_rad_s = spec.velocity_tolerance_rad_s;
  rc.settle_s = spec.settle_s;
  rc.timeout_s = spec.timeout_s;
  rc.max_error_rad = spec.max_error_rad;
  rc.rate_hz = rate_hz;
  if (const Code c = move.configure(rc, spec.gravity ? gravity : nullptr); !ok(c)) {
    return std::string("return move: ") + to_string(c);
  }
  if (const Code c = executive.set_return_move(&move); !ok(c)) {
    return std::string("return move: ") + to_string(c);
  }
  return {};
}

std::string BackendHolder::fault_text() const {
  if (!cia_hal_) return {};
  char text[256];
  return cia402::format_fault(cia_hal_->fault(), text, sizeof text);
}

void BackendHolder::print_notes(std::FILE* out) const {
  if (!cia_hal_) return;
  char text[256];
  for (int i = 0; i < cia_hal_->note_count(); ++i) {
    std::fprintf(out, "aslpd: note: %s\n", cia402::format_note(cia_hal_->note(i), text, sizeof text));
  }
  if (cia_hal_->notes_dropped() > 0) {
    std::fprintf(out, "aslpd: note: %d more notes not kept\n", cia_hal_->notes_dropped());
  }
}

std::string BackendHolder::describe_configure_failure(Code c) {
  switch (spec_.backend) {
    case Backend::kCia402:
      bus_unavailable_ = c == Code::kHalTimeout;
      return "CiA 402 drives on " + spec_.iface + ": " + fault_text();
    case Backend::kSimCan:
      bus_unavailable_ = c == Code::kHalTimeout || c == Code::kHalReadFailed ||
                         c == Code::kHalWriteFailed || c == Code::kHalDeviceFault;
      return "virtual plant on " + spec_.iface + ": " + to_string(c) +
             (c == Code::kHalTimeout ? " (is `aslpd plant --iface " + spec_.iface + "` running?)"
                                     : "");
    case Backend::kInProcess:
      break;
  }
  return std::string("executive: ") + to_string(c);
}

std::string BackendHolder::describe_activate_failure(Code c) {
  if (cia_hal_) {
    bus_unavailable_ = cia_hal_->fault().error == cia402::Error::kBootTimeout;
    return "CiA 402 bring-up on " + spec_.iface + ": " + fault_text();
  }
  return std::string("hal: ") + to_string(c);
}

void BackendHolder::print_counters(std::FILE* out, double rate_hz) {
  if (cia_hal_) {
    const auto& l = cia_hal_->bus_load();
    const auto& c = cia_hal_->counters();
    std::fprintf(out,
                 "cia402: bus load %d bits per cycle, %.1f %% of %.0f kbit/s at %.0f Hz (max "
                 "rate %.0f Hz); %llu SYNCs, %llu TPDOs, %llu SDOs (%llu retries), %llu EMCY, "
                 "%llu ignored (stale %llu, malformed %llu, unexpected %llu); %llu stale cycles, "
                 "%llu TPDOs late (%llu dropped), RPDO margin min %.1f us (%llu < 0), %llu held\n",
                 l.bits_per_cycle, 100.0 * l.load, cia_hal_->config().bitrate_bps / 1e3, rate_hz,
                 l.max_rate_hz, static_cast<unsigned long long>(c.syncs_sent),
                 static_cast<unsigned long long>(c.tpdos_received),
                 static_cast<unsigned long long>(c.sdo_requests),
                 static_cast<unsigned long long>(c.sdo_retries),
                 static_cast<unsigned long long>(c.emcys_received),
                 static_cast<unsigned long long>(c.stale_or_duplicate + c.malformed + c.unexpected),
                 static_cast<unsigned long long>(c.stale_or_duplicate),
                 static_cast<unsigned long long>(c.malformed),
                 static_cast<unsigned long long>(c.unexpected),
                 static_cast<unsigned long long>(c.stale_cycles),
                 static_cast<unsigned long long>(c.tpdo_late),
                 static_cast<unsigned long long>(c.tpdo_late_dropped),
                 c.rpdo_margins > 0 ? 1e-3 * static_cast<double>(c.rpdo_margin_min_ns) : 0.0,
                 static_cast<unsigned long long>(c.rpdo_margin_negative),
                 static_cast<unsigned long long>(c.held_cycles));
  }
  if (sim_hal_) {
    const auto& c = sim_hal_->counters();
    std::fprintf(out,
                 "sim-can: %llu frames sent, %llu states received; ignored: %llu stale, %llu "
                 "malformed, %llu unexpected; %llu timeouts\n",
                 static_cast<unsigned long long>(c.frames_sent),
                 static_cast<unsigned long long>(c.states_received),
                 static_cast<unsigned long long>(c.rejected_stale),
                 static_cast<unsigned long long>(c.rejected_malformed),
                 static_cast<unsigned long long>(c.unexpected),
                 static_cast<unsigned long long>(c.timeouts));
    simproto::Ack a{};
    if (ok(sim_hal_->query_plant(a))) {
      std::fprintf(out,
                   "virtual plant: %u ticks stepped; rejected %u length, %u unknown, %u stale, "
                   "%u joint count, %u before select/reset\n",
                   a.ticks_stepped, a.rejected_length, a.rejected_unknown, a.rejected_stale,
                   a.rejected_joints, a.rejected_not_selected);
    }
  }
}

}  // namespace aslpd::tools
