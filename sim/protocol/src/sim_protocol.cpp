#include "aslpd/sim/sim_protocol.hpp"

#include <cmath>
#include <cstring>

namespace aslpd::simproto {

namespace {

// Every frame of the protocol is an FD frame (docs/sim-protocol.md).
hal::CanFrame fd_frame() {
  hal::CanFrame f{};
  f.flags = hal::can_flag::kFd;
  return f;
}

void put_u16(hal::CanFrame& f, std::size_t at, std::uint16_t v) {
  f.data[at] = static_cast<std::uint8_t>(v & 0xFFu);
  f.data[at + 1] = static_cast<std::uint8_t>(v >> 8);
}
void put_u32(hal::CanFrame& f, std::size_t at, std::uint32_t v) {
  for (std::size_t i = 0; i < 4; ++i) f.data[at + i] = static_cast<std::uint8_t>(v >> (8 * i));
}
void put_f32(hal::CanFrame& f, std::size_t at, double v) {
  const auto x = static_cast<float>(v);
  std::uint32_t bits = 0;
  std::memcpy(&bits, &x, sizeof bits);
  put_u32(f, at, bits);
}
std::uint16_t get_u16(const hal::CanFrame& f, std::size_t at) {
  return static_cast<std::uint16_t>(f.data[at] | (f.data[at + 1] << 8));
}
std::uint32_t get_u32(const hal::CanFrame& f, std::size_t at) {
  std::uint32_t v = 0;
  for (std::size_t i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(f.data[at + i]) << (8 * i);
  return v;
}
double get_f32(const hal::CanFrame& f, std::size_t at) {
  const std::uint32_t bits = get_u32(f, at);
  float x = 0.0F;
  std::memcpy(&x, &bits, sizeof x);
  return static_cast<double>(x);
}

int joints_in_part(int joints, int part) {
  const int rest = joints - part * kJointsPerStateFrame;
  return rest < kJointsPerStateFrame ? rest : kJointsPerStateFrame;
}

}  // namespace

std::uint8_t fd_length(std::size_t bytes) {
  static constexpr std::uint8_t kLens[] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64};
  for (std::uint8_t l : kLens) {
    if (l >= bytes) return l;
  }
  return 0xFF;  // does not fit
}
std::uint8_t torque_len(int joints) {
  return fd_length(8 + 4 * static_cast<std::size_t>(joints));
}
std::uint8_t state_len(int joints_in_frame) {
  return fd_length(8 + 8 * static_cast<std::size_t>(joints_in_frame));
}
int state_parts(int joints) {
  return (joints + kJointsPerStateFrame - 1) / kJointsPerStateFrame;
}

hal::CanFrame encode_torque(std::uint32_t tick, const double* torque_Nm, int joints) {
  hal::CanFrame f = fd_frame();
  f.id = kIdTorque;
  f.len = torque_len(joints);
  put_u32(f, 0, tick);
  f.data[4] = static_cast<std::uint8_t>(joints);
  for (int i = 0; i < joints; ++i) put_f32(f, 8 + 4 * static_cast<std::size_t>(i), torque_Nm[i]);
  return f;
}

Reject decode_torque(const hal::CanFrame& f, int expected_joints, std::uint32_t& tick, double* torque_Nm) {
  if (f.len < 8) return Reject::kLength;
  const int n = f.data[4];
  if (n != expected_joints) return Reject::kJointCount;
  if (f.len != torque_len(n)) return Reject::kLength;
  for (int i = 0; i < n; ++i) {
    const double t = get_f32(f, 8 + 4 * static_cast<std::size_t>(i));
    if (!std::isfinite(t)) return Reject::kUnknown;
  }
  tick = get_u32(f, 0);
  for (int i = 0; i < n; ++i) torque_Nm[i] = get_f32(f, 8 + 4 * static_cast<std::size_t>(i));
  return Reject::kNone;
}

hal::CanFrame encode_state(std::uint32_t id, std::uint32_t index, const double* q_rad,
                   const double* qdot_rad_s, int joints, int part, std::uint16_t flags) {
  hal::CanFrame f = fd_frame();
  f.id = id;
  const int m = joints_in_part(joints, part);
  f.len = state_len(m);
  put_u32(f, 0, index);
  f.data[4] = static_cast<std::uint8_t>(joints);
  f.data[5] = static_cast<std::uint8_t>(part);
  put_u16(f, 6, flags);
  const int first = part * kJointsPerStateFrame;
  for (int i = 0; i < m; ++i) {
    put_f32(f, 8 + 4 * static_cast<std::size_t>(i), q_rad[first + i]);
    put_f32(f, 8 + 4 * static_cast<std::size_t>(m + i), qdot_rad_s[first + i]);
  }
  return f;
}

Reject decode_state(const hal::CanFrame& f, int expected_joints, StateHeader& h, double* q_rad,
                    double* qdot_rad_s) {
  if (f.len < 8) return Reject::kLength;
  const int n = f.data[4];
  const int part = f.data[5];
  if (n != expected_joints || n < 1 || n > kMaxJoints) return Reject::kJointCount;
  if (part >= state_parts(n)) return Reject::kUnknown;
  const int m = joints_in_part(n, part);
  if (f.len != state_len(m)) return Reject::kLength;
  for (int i = 0; i < 2 * m; ++i) {
    if (!std::isfinite(get_f32(f, 8 + 4 * static_cast<std::size_t>(i)))) return Reject::kUnknown;
  }
  h.index = get_u32(f, 0);
  h.joints = n;
  h.part = part;
  h.flags = get_u16(f, 6);
  const int first = part * kJointsPerStateFrame;
  for (int i = 0; i < m; ++i) {
    q_rad[first + i] = get_f32(f, 8 + 4 * static_cast<std::size_t>(i));
    qdot_rad_s[first + i] = get_f32(f, 8 + 4 * static_cast<std::size_t>(m + i));
  }
  return Reject::kNone;
}

hal::CanFrame encode_select(const Select& s) {
  hal::CanFrame f = fd_frame();
  f.id = kIdSelect;
  f.len = 12;
  f.data[0] = static_cast<std::uint8_t>(s.robot);
  put_u16(f, 2, static_cast<std::uint16_t>(s.substeps));
  put_f32(f, 4, s.disturbance);
  put_f32(f, 8, s.period_s);
  return f;
}

Reject decode_select(const hal::CanFrame& f, Select& s) {
  if (f.len != 12) return Reject::kLength;
  const std::uint8_t robot = f.data[0];
  if (robot != static_cast<std::uint8_t>(Robot::kSerialArm) &&
      robot != static_cast<std::uint8_t>(Robot::kFiveBar)) {
    return Reject::kUnknown;
  }
  const int substeps = get_u16(f, 2);
  const double a = get_f32(f, 4);
  const double period = get_f32(f, 8);
  if (substeps < 1 || substeps > 64 || !std::isfinite(a) || !(period > 0.0) ||
      !std::isfinite(period)) {
    return Reject::kUnknown;
  }
  s.robot = static_cast<Robot>(robot);
  s.substeps = substeps;
  s.disturbance = a;
  s.period_s = period;
  return Reject::kNone;
}

hal::CanFrame encode_ack(const Ack& a) {
  hal::CanFrame f = fd_frame();
  f.id = kIdAck;
  f.len = 32;
  f.data[0] = a.command;
  f.data[1] = a.status;
  f.data[2] = static_cast<std::uint8_t>(a.joints);
  put_u32(f, 4, a.rejected_length);
  put_u32(f, 8, a.rejected_unknown);
  put_u32(f, 12, a.rejected_stale);
  put_u32(f, 16, a.rejected_joints);
  put_u32(f, 20, a.rejected_not_selected);
  put_u32(f, 24, a.ticks_stepped);
  return f;
}

Reject decode_ack(const hal::CanFrame& f, Ack& a) {
  if (f.len != 32) return Reject::kLength;
  a.command = f.data[0];
  a.status = f.data[1];
  a.joints = f.data[2];
  a.rejected_length = get_u32(f, 4);
  a.rejected_unknown = get_u32(f, 8);
  a.rejected_stale = get_u32(f, 12);
  a.rejected_joints = get_u32(f, 16);
  a.rejected_not_selected = get_u32(f, 20);
  a.ticks_stepped = get_u32(f, 24);
  return Reject::kNone;
}

hal::CanFrame encode_hold() {
  hal::CanFrame f = fd_frame();
  f.id = kIdHold;
  return f;
}

hal::CanFrame encode_query() {
  hal::CanFrame f = fd_frame();
  f.id = kIdQuery;
  return f;
}

}  // namespace aslpd::simproto
