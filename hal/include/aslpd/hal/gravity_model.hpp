// The holding torque of an arm at rest: G(q), the torque each joint needs so that the arm
// does not move under gravity (and any other static load the model knows). Shared by the
// control core (the return move's gravity compensation, firmware/) and the drive backends
// (the torque preloaded before a CiA 402 power stage comes on, hal/cia402), which meet only
// in this interface folder: neither may depend on sim/, whose models implement it in the
// tools and tests (aslpd::tools::SerialArmGravity).
// Why here and not in firmware/: hal/cia402 must not link the control core.
// Rules: holding_torque() does not allocate, throw or block; it is called on the tick path
// of the return move and once per drive enable. Cost: the implementation's (the serial arm:
// two cosines).
#pragma once

#include "aslpd/types.hpp"

namespace aslpd::hal {

class GravityModel {
 public:
  GravityModel() = default;
  GravityModel(const GravityModel&) = delete;
  GravityModel& operator=(const GravityModel&) = delete;
  virtual ~GravityModel() = default;

  virtual int joints() const = 0;
  // torque_Nm (resized to joints()) = the joint torques that hold the arm at rest at q_rad.
  virtual void holding_torque(const JointVector& q_rad, JointVector& torque_Nm) const = 0;
};

}  // namespace aslpd::hal
