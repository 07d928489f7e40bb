// A joint's configuration against its drive's EDS (CiA 306): the objects cyclic synchronous
// torque over PDOs needs, their access and PDO mapping, the PDO counts, the scales the
// master would refuse at bring-up (0x6076, 0x608F, 0x6091), and the keys the drive cannot
// honour. Caught here, before anything runs, instead of at bring-up with the arm on the bus.
// Every problem is located at joints[i].eds and names the EDS section and its line.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "aslpd/eds/eds.hpp"
#include "config_internal.hpp"

namespace aslpd::config::detail {

namespace {

std::string hex4(std::uint16_t index) {
  char b[8];
  std::snprintf(b, sizeof b, "0x%04X", index);
  return b;
}
std::string g(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.10g", v);
  return b;
}

// Relative difference beyond the master's own bring-up tolerance (0.1 %).
bool differs(double drive, double cfg) {
  return std::fabs(drive - cfg) > 1e-3 * std::fabs(cfg);
}

struct Needed {
  std::uint16_t index;
  const char* name;
};
// What CST over PDOs reads or writes (hal/cia402 bring-up and the cyclic PDOs).
constexpr Needed kNeeded[] = {{0x1000, "device type"},
                              {0x6040, "controlword"},
                              {0x6041, "statusword"},
                              {0x6060, "modes of operation"},
                              {0x6061, "modes of operation display"},
                              {0x6064, "position actual value"},
                              {0x606C, "velocity actual value"},
                              {0x6071, "target torque"},
                              {0x6072, "max torque"},
                              {0x6076, "motor rated torque"},
                              {0x6502, "supported drive modes"},
                              {0x1400, "RPDO1 communication parameter"},
                              {0x1600, "RPDO1 mapping"},
                              {0x1800, "TPDO1 communication parameter"},
                              {0x1A00, "TPDO1 mapping"},
                              {0x1801, "TPDO2 communication parameter"},
                              {0x1A01, "TPDO2 mapping"}};

// CiA 306: rww is mappable into RPDOs only, rwr into TPDOs only.
bool rpdo_mappable(const eds::Object& o) {
  return o.pdo_mapping && eds::writable(o.access) && o.access != eds::Access::kRwr;
}
bool tpdo_mappable(const eds::Object& o) {
  return o.pdo_mapping && o.access != eds::Access::kWo && o.access != eds::Access::kRww;
}

class JointEds {
 public:
  JointEds(Context& ctx, const JointConfig& j, std::string key, const eds::Eds& e)
      : ctx_(ctx), j_(j), key_(std::move(key)), e_(e), at_(ctx.locate(key_)) {}

  void check() {
    counts();
    needed();
    access_and_mapping();
    fixed_mappings();
    if (!j_.scale_from_drive) scales();
    if (j_.brake_control && !e_.has(0x60FE)) {
      error(e_.file +
            ": no object 0x60FE (digital outputs), which brake.control: true needs "
            "(bit 0 of 0x60FE:1 releases the brake)");
    }
    unhonoured();
  }

 private:
  void error(const std::string& m) { ctx_.error_at(at_.first, at_.second, key_, m); }
  void warning(const std::string& m) { ctx_.warning_at(at_.first, at_.second, key_, m); }
  std::string device_where() const {
    return e_.file + ":[DeviceInfo] (line " + std::to_string(e_.device.line) + ")";
  }
  bool velocity_needed() const { return !j_.velocity_from_position; }

  void counts() {
    const eds::DeviceInfo& d = e_.device;
    auto said = [](int n) { return n < 0 ? std::string("not given") : std::to_string(n); };
    if (d.nr_rxpdo < 1) {
      error(device_where() + ": NrOfRXPDO " + said(d.nr_rxpdo) +
            ", but CST needs 1 RPDO (controlword + target torque)");
    }
    if (d.nr_txpdo < 2) {
      error(device_where() + ": NrOfTXPDO " + said(d.nr_txpdo) +
            ", but CST needs 2 TPDOs (position + velocity actual, statusword)");
    }
  }

  void needed() {
    for (const Needed& n : kNeeded) {
      if (n.index == 0x606C && !velocity_needed()) continue;
      if (e_.has(n.index)) continue;
      error(e_.file + ": no object " + hex4(n.index) + " (" + n.name +
            "), which cyclic synchronous torque over PDOs needs" +
            (n.index == 0x606C ? " (or velocity_from_position: true)" : ""));
    }
  }

  void access_and_mapping() {
    for (std::uint16_t index : {std::uint16_t{0x6040}, std::uint16_t{0x6071}}) {
      const eds::Object* o = e_.find(index);
      if (o == nullptr) continue;
      if (!eds::writable(o->access)) {
        error(e_.where(*o) + ": AccessType " + eds::to_string(o->access) + ": " + hex4(index) +
              " must be writable (the master sends it in RPDO1 every SYNC)");
      } else if (!rpdo_mappable(*o)) {
        error(e_.where(*o) + ": PDOMapping " + (o->pdo_mapping ? "1" : "0") + ", AccessType " +
              eds::to_string(o->access) + ": " + hex4(index) + " cannot be mapped into RPDO1");
      }
    }
    for (std::uint16_t index :
         {std::uint16_t{0x6064}, std::uint16_t{0x606C}, std::uint16_t{0x6041}}) {
      if (index == 0x606C && !velocity_needed()) continue;
      const eds::Object* o = e_.find(index);
      if (o == nullptr || tpdo_mappable(*o)) continue;
      error(e_.where(*o) + ": PDOMapping " + (o->pdo_mapping ? "1" : "0") + ", AccessType " +
            eds::to_string(o->access) + ": " + hex4(index) + " cannot be mapped into a TPDO" +
            (index == 0x606C ? " (set velocity_from_position: true to derive velocity from "
                               "positions)"
                             : ""));
    }
  }

  // A read-only mapping is the drive's own: said as a warning, and what it carries must
  // include what we need (the master follows it, it cannot add an object to it).
  void fixed_mappings() {
    std::vector<std::uint16_t> rpdo, tpdo;
    bool rpdo_fixed = false, tpdo_fixed = false;
    for (std::uint16_t map :
         {std::uint16_t{0x1600}, std::uint16_t{0x1A00}, std::uint16_t{0x1A01}}) {
      const eds::Object* s0 = e_.find(map, 0);
      if (s0 == nullptr || eds::writable(s0->access)) continue;
      warning(e_.where(*s0) + ": AccessType " + eds::to_string(s0->access) +
              ": fixed PDO mapping: the master reads and follows it");
      const bool rx = map == 0x1600;
      (rx ? rpdo_fixed : tpdo_fixed) = true;
      const int count = s0->has_default ? static_cast<int>(s0->default_value) : 0;
      for (int s = 1; s <= count && s <= 64; ++s) {
        const eds::Object* m = e_.find(map, static_cast<std::uint8_t>(s));
        if (m == nullptr || !m->has_default) continue;
        (rx ? rpdo : tpdo).push_back(static_cast<std::uint16_t>(m->default_value >> 16));
      }
    }
    auto carries = [](const std::vector<std::uint16_t>& v, std::uint16_t i) {
      for (std::uint16_t x : v) {
        if (x == i) return true;
      }
      return false;
    };
    if (rpdo_fixed) {
      for (std::uint16_t need : {std::uint16_t{0x6040}, std::uint16_t{0x6071}}) {
        if (!carries(rpdo, need)) {
          error(e_.where(*e_.find(0x1600, 0)) + ": the fixed RPDO1 mapping carries no " +
                hex4(need));
        }
      }
    }
    if (tpdo_fixed) {
      for (std::uint16_t need :
           {std::uint16_t{0x6064}, std::uint16_t{0x606C}, std::uint16_t{0x6041}}) {
        if (need == 0x606C && !velocity_needed()) continue;
        if (!carries(tpdo, need)) {
          const eds::Object* s0 = e_.find(0x1A00, 0);
          if (s0 == nullptr) s0 = e_.find(0x1A01, 0);
          error(e_.where(*s0) + ": the fixed TPDO mappings (0x1A00, 0x1A01) carry no " +
                hex4(need) +
                (need == 0x606C ? " (set velocity_from_position: true to derive velocity)" : ""));
        }
      }
    }
  }

  // The EDS's defaults against the configuration; skipped when the EDS gives none.
  void scales() {
    const eds::Object* t = e_.find(0x6076);
    if (t != nullptr && t->has_default && j_.motor_rated_torque_Nm > 0.0) {
      const double cfg_mNm = j_.motor_rated_torque_Nm * 1000.0;
      if (differs(static_cast<double>(t->default_value), cfg_mNm)) {
        error(e_.where(*t) + ": DefaultValue " + std::to_string(t->default_value) +
              " mN m, but motor_rated_torque_Nm is " + g(j_.motor_rated_torque_Nm) + " N m (" +
              g(cfg_mNm) + " mN m)");
      }
    }
    const eds::Object* i1 = e_.find(0x608F, 1);
    const eds::Object* i2 = e_.find(0x608F, 2);
    if (i1 != nullptr && i2 != nullptr && i1->has_default && i2->has_default &&
        i2->default_value > 0 && j_.encoder_counts_per_rev > 0) {
      const double counts =
          static_cast<double>(i1->default_value) / static_cast<double>(i2->default_value);
      if (differs(counts, static_cast<double>(j_.encoder_counts_per_rev))) {
        error(e_.where(*i1) + ": DefaultValue " + std::to_string(i1->default_value) +
              " increments per " + std::to_string(i2->default_value) +
              " motor revolution(s) (0x608F:2), but encoder_counts_per_rev is " +
              std::to_string(j_.encoder_counts_per_rev));
      }
    }
    const eds::Object* g1 = e_.find(0x6091, 1);
    const eds::Object* g2 = e_.find(0x6091, 2);
    if (g1 != nullptr && g2 != nullptr && g1->has_default && g2->has_default &&
        g2->default_value > 0) {
      const double gear =
          static_cast<double>(g1->default_value) / static_cast<double>(g2->default_value);
      if (differs(gear, j_.gear_ratio)) {
        error(e_.where(*g1) + ": DefaultValue " + std::to_string(g1->default_value) +
              " motor revolutions per " + std::to_string(g2->default_value) +
              " shaft revolution(s) (0x6091:2), but gear_ratio is " + g(j_.gear_ratio));
      }
    }
  }

  // Keys the master writes to an object this drive does not have: the run goes ahead, the
  // key does nothing (the master notes it at bring-up too).
  void unhonoured() {
    if (!e_.has(0x6080)) {
      if (!e_.has(0x607F)) {
        warning(e_.file +
                ": neither 0x6080 (max motor speed) nor 0x607F (max profile "
                "velocity): max speed cannot be set in the drive (max_velocity_rad_s is not "
                "sent)");
      } else {
        warning(e_.file +
                ": no 0x6080 (max motor speed): max_velocity_rad_s is set as 0x607F "
                "(max profile velocity, in 0x606C units)");
      }
    }
    if (!e_.has(0x6007)) {
      warning(e_.file +
              ": no 0x6007 (abort connection option code): abort_connection_option "
              "cannot be set; the drive's own reaction to a lost master applies");
    }
  }

  Context& ctx_;
  const JointConfig& j_;
  std::string key_;
  const eds::Eds& e_;
  std::pair<int, int> at_;
};

}  // namespace

void check_eds(Context& ctx, const Config& cfg) {
  for (std::size_t i = 0; i < cfg.joints.size(); ++i) {
    const JointConfig& j = cfg.joints[i];
    if (j.eds_path.empty()) continue;
    const std::string key = "joints[" + std::to_string(i) + "].eds";
    const eds::ParseResult r = eds::parse_file(j.eds_path, j.node_id);
    if (!r.ok()) {
      const auto [line, col] = ctx.locate(key);
      ctx.error_at(line, col, key, r.error);
      continue;
    }
    JointEds(ctx, j, key, r.eds).check();
  }
}

}  // namespace aslpd::config::detail
