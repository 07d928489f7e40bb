// One iteration-0 step of the law with hand-computed torque: e = 0.2, e' = 0.5,
// Kp0 = Kd0 = 20 -> T = 14 N m. Exit 0 when the installed library agrees.
#include <aslpd/controller.hpp>
#include <aslpd/hal/posix_clock.hpp>
#include <cmath>
#include <cstdio>
#include <vector>

int main() {
  aslpd::ControllerConfig c{};
  c.joints = 1;
  c.kp0.setConstant(1, 20.0);
  c.kd0.setConstant(1, 20.0);
  c.period_s = 1e-3;
  std::vector<double> mem(aslpd::FeedforwardStore::required_doubles(4, 1, 2));
  aslpd::AslPdController ctl;
  if (ctl.configure(c, mem, 4) != aslpd::Code::kOk) return 2;
  if (ctl.begin_iteration(0, 4) != aslpd::Code::kOk) return 3;
  aslpd::ReferenceSample ref;
  ref.q_rad.setConstant(1, 0.3);
  ref.qdot_rad_s.setConstant(1, 1.0);
  ref.qddot_rad_s2.setZero(1);
  aslpd::hal::JointState st;
  st.q_rad.setConstant(1, 0.1);
  st.qdot_rad_s.setConstant(1, 0.5);
  st.sample_tick = 0;
  aslpd::StepOutput out;
  if (ctl.step(0, ref, st, out) != aslpd::Code::kOk) return 4;
  aslpd::hal::PosixClock clock;
  std::printf("torque %.6f N m at t = %lld ns\n", out.torque_Nm(0),
              static_cast<long long>(clock.now_ns()));
  return std::fabs(out.torque_Nm(0) - 14.0) < 1e-12 ? 0 : 1;
}
