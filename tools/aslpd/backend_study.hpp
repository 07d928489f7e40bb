// The backend a study or `aslpd run` drives, built from one description: the in-process
// plant (hal/inprocess), the virtual plant over CAN (hal/sim) or CiA 402 drives
// (hal/cia402). Shared by `reproduce serial` (SerialStudy) and `run CONFIG`, so that the
// two construct, open and describe their backends the same way.
//
// open() allocates and opens everything (sockets, HAL objects) before the first tick;
// nothing here is on the tick path. It refuses options a backend cannot honour (a delay
// or sensor model on CAN) with a message, and tells a bad configuration (exit 2) apart
// from a bus or plant that is not there (bus_unavailable(): exit 4).
#pragma once

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "aslpd/cia402/cia402_hal.hpp"
#include "aslpd/cia402/socket_options.hpp"
#include "aslpd/executive.hpp"
#include "aslpd/hal/gravity_model.hpp"
#include "aslpd/hal/inprocess_hal.hpp"
#include "aslpd/hal/sim_can_hal.hpp"
#include "aslpd/hal/sim_socket.hpp"
#include "aslpd/return_move.hpp"
#include "aslpd/sim/measured_plant.hpp"
#include "aslpd/socketcan/socket_can_bus.hpp"

namespace aslpd::tools {

enum class Backend : std::uint8_t {
  kInProcess,  // plant in this process (hal/inprocess)
  kSimCan,     // virtual plant process over CAN (hal/sim), e.g. on vcan0
  kCia402,     // CiA 402 drives over CANopen (hal/cia402): real or `aslpd plant --protocol cia402`
};
const char* to_string(Backend b);

struct BackendSpec {
  Backend backend = Backend::kInProcess;
  std::string iface = "vcan0";  // sim-can, cia402
  // in-process: encoder-like noise and quantisation, and the actuation delay.
  sim::SensorModel sensor{};
  int actuation_delay_ticks = 0;
  // sim-can: what the virtual plant simulates, and how long it may take to answer.
  hal::SimCanConfig sim_can{};
  // cia402: the drives; cia402_bus: use this bus instead of opening `iface` (tests).
  cia402::Cia402Config cia402{};
  hal::CanBus* cia402_bus = nullptr;
  // cia402: the loop's gravity model, for the holding-torque preload before enable and the
  // safe stop's holding torque (must outlive the backend); nullptr: no preload (0 N m).
  const hal::GravityModel* gravity = nullptr;
  // A real arm between iterations (issue 5): the backend never resets the plant, a return
  // move brings it back. cia402: no simulation-reset object 0x2F00 (simulation_reset is
  // cleared); in-process: no reset, and the plant (made at rest, both links horizontal) is
  // held by `gravity`'s holding torque there before the first command, as the drives'
  // preload holds it (zero without a model).
  bool real_arm = false;
};

// The return move between iterations (firmware ReturnMove), as `reproduce serial
// --return-move` (SerialStudyConfig) and `run CONFIG` (task.between_iterations) give it.
// Defaults: the paper's two-link arm. The per-joint lists need one entry per joint.
struct ReturnMoveSpec {
  bool gravity = true;  // G(q) of the loop's model; false: the learned hold torque
  double max_velocity_rad_s = 1.0;
  double max_acceleration_rad_s2 = 4.0;
  double position_tolerance_rad = 2e-3;
  double velocity_tolerance_rad_s = 1e-2;
  double settle_s = 0.2;
  double timeout_s = 15.0;
  double max_error_rad = 0.5;
  // Stiffer than the learning law's Kp0 = (20, 10): the move holds the arm against the
  // disturbance within the tolerance (0.3 N m / 400 N m/rad < 1e-3 rad).
  std::vector<double> kp_Nm_per_rad{400.0, 200.0};
  std::vector<double> kd_Nm_s_per_rad{80.0, 40.0};
  std::vector<double> max_torque_Nm{500.0, 500.0};
};

// Configures `move` for `joints` joints at `rate_hz` (gravity: the loop's model, used when
// spec.gravity, else nullptr) and hands it to the executive. Empty string on success.
std::string configure_return_move(const ReturnMoveSpec& spec, int joints, double rate_hz,
                                  const hal::GravityModel* gravity, ReturnMove& move,
                                  TickExecutive& executive);

class BackendHolder {
 public:
  // Builds and opens the backend. `plant` is the simulated plant of the in-process
  // backend (ignored otherwise; it must outlive this object). Empty string on success.
  std::string open(const BackendSpec& spec, sim::Plant* plant);
  // Drops the backend (closes its sockets); call before the plant it uses goes away.
  void close();
  hal::Hal& hal() { return *active_; }
  bool bus_unavailable() const { return bus_unavailable_; }
  // The actuation delay the loop sees: the option in-process, one period on CiA 402
  // (synchronous PDOs), none on sim-can (zero-order hold lockstep).
  int delay_ticks() const { return delay_ticks_; }

  // Messages for a failed TickExecutive::configure() or Hal::activate(), naming the
  // drive and cause on CiA 402 and the missing plant process on sim-can; they also set
  // bus_unavailable() where the bus or the plant did not answer.
  std::string describe_configure_failure(Code c);
  std::string describe_activate_failure(Code c);
  // After a run: bus load and frame counters (CAN backends; nothing in-process).
  void print_counters(std::FILE* out, double rate_hz);
  // After a fault: the drive and the cause (CiA 402), or empty.
  std::string fault_text() const;
  // cia402: what bring-up noted (absent optional objects, read-only ones verified, the
  // scale taken from the drive), one line each ("aslpd: note: drive 2 (node 2): ..."),
  // after activate(); nothing for the other backends or when there is nothing to say.
  void print_notes(std::FILE* out) const;

  hal::InProcessHal* inprocess_hal() { return inproc_.get(); }
  hal::SimCanHal* sim_can_hal() { return sim_hal_.get(); }
  cia402::Cia402Hal* cia402_hal() { return cia_hal_.get(); }

 private:
  BackendSpec spec_{};
  std::unique_ptr<sim::MeasuredPlant> measured_;
  std::unique_ptr<hal::InProcessHal> inproc_;
  std::unique_ptr<socketcan::SocketCanBus> io_;
  std::unique_ptr<hal::SimCanHal> sim_hal_;
  std::unique_ptr<socketcan::SocketCanBus> cia_bus_;
  std::unique_ptr<cia402::Cia402Hal> cia_hal_;
  hal::Hal* active_ = nullptr;
  bool bus_unavailable_ = false;
  int delay_ticks_ = 0;
};

}  // namespace aslpd::tools
