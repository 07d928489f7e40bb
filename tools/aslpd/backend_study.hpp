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

#include "aslpd/cia402/cia402_hal.hpp"
#include "aslpd/hal/gravity_model.hpp"
#include "aslpd/hal/inprocess_hal.hpp"
#include "aslpd/hal/sim_can_hal.hpp"
#include "aslpd/hal/socket_frame_io.hpp"
#include "aslpd/sim/measured_plant.hpp"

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
  cia402::CanBus* cia402_bus = nullptr;
  // cia402: the loop's gravity model, for the holding-torque preload before enable and the
  // safe stop's holding torque (must outlive the backend); nullptr: no preload (0 N m).
  const hal::GravityModel* gravity = nullptr;
};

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

  hal::InProcessHal* inprocess_hal() { return inproc_.get(); }
  hal::SimCanHal* sim_can_hal() { return sim_hal_.get(); }
  cia402::Cia402Hal* cia402_hal() { return cia_hal_.get(); }

 private:
  BackendSpec spec_{};
  std::unique_ptr<sim::MeasuredPlant> measured_;
  std::unique_ptr<hal::InProcessHal> inproc_;
  std::unique_ptr<hal::SocketFrameIo> io_;
  std::unique_ptr<hal::SimCanHal> sim_hal_;
  std::unique_ptr<cia402::SocketCanBus> cia_bus_;
  std::unique_ptr<cia402::Cia402Hal> cia_hal_;
  hal::Hal* active_ = nullptr;
  bool bus_unavailable_ = false;
  int delay_ticks_ = 0;
};

}  // namespace aslpd::tools
