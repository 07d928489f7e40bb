// The serial arm's gravity G(q) (sim/, Section 4.1) as the holding-torque model the control
// core and the drive backends take (hal::GravityModel): the tools and tests wire it in, so
// that neither firmware/ nor hal/cia402 depends on sim/. Cost of holding_torque(): two cosines.
#pragma once

#include "aslpd/hal/gravity_model.hpp"
#include "aslpd/sim/serial_arm.hpp"

namespace aslpd::tools {

class SerialArmGravity final : public hal::GravityModel {
 public:
  explicit SerialArmGravity(const sim::SerialArmParams& p = {}) : model_(p) {}
  int joints() const override { return 2; }
  void holding_torque(const JointVector& q_rad, JointVector& torque_Nm) const override {
    const Eigen::Vector2d g = model_.gravity(Eigen::Vector2d(q_rad(0), q_rad(1)));
    torque_Nm.resize(2);
    torque_Nm(0) = g(0);
    torque_Nm(1) = g(1);
  }

 private:
  sim::SerialArmModel model_;
};

// task.gravity_model: none (issue 14): an arm without gravity load, zero holding torque for
// every joint. A model rather than no model, so that "none" is zero everywhere: without one
// the CiA 402 safe stop repeats the last command instead (docs/cia402.md, safe stop).
class ZeroGravity final : public hal::GravityModel {
 public:
  explicit ZeroGravity(int joints) : joints_(joints) {}
  int joints() const override { return joints_; }
  void holding_torque(const JointVector&, JointVector& torque_Nm) const override {
    torque_Nm.setZero(joints_);
  }

 private:
  int joints_;
};

}  // namespace aslpd::tools
