// PDO engine: the TPDOs (synchronous ones at each SYNC with the values sampled there,
// event-driven ones (254/255) when their data change) and the RPDOs (checked against the
// mapping's length and the 0x1007 synchronous window when they arrive, latched at the next
// SYNC: their objects written, a controlword applied, 0x60FE:1 acting on the brake, and the
// torque the power stage applies recomputed). Generic mapping, as the master maps them.
// Cost: O(nodes x PDOs x mapped objects) per SYNC, each object a dictionary find.
#include <cstring>

#include "node.hpp"

namespace aslpd::sim {

using namespace vd;

void VirtualDrives::emit_events(int i) {
  Node& n = nodes_[static_cast<std::size_t>(i)];
  if (n.nmt != 0x05 || n.silent_tpdo) return;
  for (int k = 0; k < kPdos; ++k) {
    const auto comm = static_cast<std::uint16_t>(0x1800 + k);
    const auto map = static_cast<std::uint16_t>(0x1A00 + k);
    if (!n.pdo_valid(comm)) continue;
    const std::uint32_t type = n.get(comm, 2);
    if (type != 254 && type != 255) continue;
    std::uint8_t buf[8]{};
    int bytes = 0;
    const std::uint32_t count = n.get(map, 0);
    for (std::uint8_t s = 1; s <= count && s <= 8; ++s) {
      const std::uint32_t e = n.get(map, s);
      const Entry* obj =
          n.find(static_cast<std::uint16_t>(e >> 16), static_cast<std::uint8_t>((e >> 8) & 0xFFu));
      const int len = static_cast<int>((e & 0xFFu) / 8u);
      const std::uint32_t v = obj != nullptr ? obj->value : 0;
      for (int b = 0; b < len && bytes < 8; ++b)
        buf[bytes++] = static_cast<std::uint8_t>((v >> (8 * b)) & 0xFFu);
    }
    if (n.tpdo_sent[k] && std::memcmp(buf, n.tpdo_last[k], 8) == 0) continue;
    std::memcpy(n.tpdo_last[k], buf, 8);
    n.tpdo_sent[k] = true;
    CanFrame f = frame(n.get(comm, 1) & 0x7FFu, static_cast<std::uint8_t>(bytes));
    std::memcpy(f.data.data(), buf, 8);
    emit(f);
    ++counters_.tpdos_sent;
  }
}

void VirtualDrives::send_sync_tpdos() {
  for (int i = 0; i < cfg_.count; ++i) {
    Node& n = nodes_[static_cast<std::size_t>(i)];
    if (n.nmt != 0x05 || n.silent_tpdo) continue;
    for (int k = 0; k < kPdos; ++k) {
      const auto comm = static_cast<std::uint16_t>(0x1800 + k);
      const auto map = static_cast<std::uint16_t>(0x1A00 + k);
      if (!n.pdo_valid(comm)) continue;
      const std::uint32_t type = n.get(comm, 2);
      if (type < 1 || type > 240) continue;
      if (++n.tpdo_sync_count[k] < type) continue;
      n.tpdo_sync_count[k] = 0;
      CanFrame fr = frame(n.get(comm, 1) & 0x7FFu, 0);
      int bytes = 0;
      const std::uint32_t count = n.get(map, 0);
      for (std::uint8_t s = 1; s <= count && s <= 8; ++s) {
        const std::uint32_t e = n.get(map, s);
        std::uint32_t val =
            n.get(static_cast<std::uint16_t>(e >> 16), static_cast<std::uint8_t>((e >> 8) & 0xFFu));
        if ((e >> 16) == 0x6064u && n.position_jump != 0) {
          val = static_cast<std::uint32_t>(static_cast<std::int32_t>(val) + n.position_jump);
        }
        const int len = static_cast<int>((e & 0xFFu) / 8u);
        for (int b = 0; b < len && bytes < 8; ++b) {
          fr.data[static_cast<std::size_t>(bytes++)] =
              static_cast<std::uint8_t>((val >> (8 * b)) & 0xFFu);
        }
      }
      fr.len = static_cast<std::uint8_t>(bytes);
      emit(fr);
      ++counters_.tpdos_sent;
    }
    n.position_jump = 0;  // one frame only
  }
}

void VirtualDrives::latch_rpdos() {
  for (int i = 0; i < cfg_.count; ++i) {
    Node& n = nodes_[static_cast<std::size_t>(i)];
    for (int k = 0; k < kPdos; ++k) {
      if (!n.rpdo_pending[k]) continue;
      n.rpdo_pending[k] = false;
      const auto map = static_cast<std::uint16_t>(0x1600 + k);
      int at = 0;
      bool new_cw = false;
      bool brake = false;
      std::uint16_t cw = 0;
      const std::uint32_t count = n.get(map, 0);
      for (std::uint8_t s = 1; s <= count && s <= 8; ++s) {
        const std::uint32_t e = n.get(map, s);
        const int len = static_cast<int>((e & 0xFFu) / 8u);
        std::uint32_t val = 0;
        for (int b = 0; b < len; ++b)
          val |= static_cast<std::uint32_t>(n.rpdo_data[k][at + b]) << (8 * b);
        at += len;
        const auto idx = static_cast<std::uint16_t>(e >> 16);
        n.set(idx, static_cast<std::uint8_t>((e >> 8) & 0xFFu), val);
        if (idx == 0x6040) {
          new_cw = true;
          cw = static_cast<std::uint16_t>(val);
        }
        brake = brake || idx == 0x60FE;
      }
      if (new_cw) controlword(i, cw);
      if (brake) {  // 0x60FE:1 from the RPDO acts at the SYNC, like the torque
        check_brake(i);
        update_hold();
      }
    }
    if (n.state == DriveState::kOperationEnabled) {
      const bool was_limited = n.limit_active;
      n.active_torque_pm = n.applied_torque_pm(n.limit_active);
      if (n.limit_active != was_limited) {  // statusword bit 11 changed
        n.set(0x6041, 0, n.statusword());
        emit_events(i);
      }
    } else {
      n.active_torque_pm = 0;
    }
  }
}

// An RPDO of node i (operational): true if the frame is one of its RPDOs (taken), whether
// accepted, refused for its length (EMCY 0x8210) or discarded as late.
bool VirtualDrives::receive_rpdo(int i, const CanFrame& in, std::int64_t now_ns) {
  Node& n = nodes_[static_cast<std::size_t>(i)];
  for (int k = 0; k < kPdos; ++k) {
    const auto comm = static_cast<std::uint16_t>(0x1400 + k);
    if (!n.pdo_valid(comm) || in.id != (n.get(comm, 1) & 0x7FFu)) continue;
    std::uint32_t bits = 0;
    const std::uint32_t count = n.get(static_cast<std::uint16_t>(0x1600 + k), 0);
    for (std::uint8_t s = 1; s <= count; ++s)
      bits += n.get(static_cast<std::uint16_t>(0x1600 + k), s) & 0xFFu;
    if (in.len * 8u != bits) {
      ++counters_.rpdo_length_errors;
      emcy(i, 0x8210);
      return true;
    }
    // 0x1007 synchronous window: a synchronous RPDO later than the window after the SYNC
    // is discarded (CiA 301), as a real drive does with a late PDO.
    const std::uint32_t window_us = n.get(0x1007, 0);
    if (window_us > 0 && sync_seen_ &&
        now_ns - last_sync_ns_ > static_cast<std::int64_t>(window_us) * 1000) {
      ++counters_.rpdos_late;
      return true;
    }
    ++counters_.rpdos;
    std::memcpy(n.rpdo_data[k], in.data.data(), 8);
    n.rpdo_pending[k] = true;
    n.last_rpdo_ns = now_ns;
    n.rpdo_expired = false;
    return true;
  }
  return false;
}

}  // namespace aslpd::sim
