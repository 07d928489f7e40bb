// Cia402Hal's PDO set-up and the tick path's use of the PDO plan (pdo_plan.hpp).
//
// Bring-up (plan_pdos, per drive, after every drive passed check_drive): RPDO1, TPDO1 and
// TPDO2 in the CiA 301 order (invalidate the COB-ID, transmission type, event timer, sub0 =
// 0, entries, sub0 = count, validate). Where the mapping object is read-only (0x06010002 on
// sub0: drives with a static mapping) the master reads sub0 and the entries and follows
// them; the plan then says where each object we use sits, or the drive is refused
// (kPdoMappingFixed) before NMT start, so no PDO of an unknown layout ever goes out. Where
// TPDO2's event-driven type 255 is refused with 0x06090030 (drives that send only on SYNC)
// the statusword goes synchronous (type 1), said once as a note. Either may make frames
// longer or more: the bus load is computed again from the plans (refused above
// max_bus_load, naming the drive).
//
// Costs: bring-up: per PDO 5 + entries SDO writes (our mapping) or 4 writes + 1 + entries
// reads (a fixed one), each bounded by sdo_timeout_s and retries. Tick path (on_tpdo): one
// decode_tpdo (O(8)) and a few compares; no heap, no exceptions, no locks, no text.
#include <cmath>

#include "aslpd/cia402/cia402_hal.hpp"
#include "try_error.hpp"

namespace aslpd::cia402 {

Error Cia402Hal::setup_pdo(int d, std::uint16_t comm, std::uint16_t map, std::uint32_t cob_id,
                           std::uint8_t type, const std::uint32_t* entries, int count,
                           bool type_fallback, PdoLayout& out) {
  ASLPD_TRY(sdo_write(d, comm, 1, cob::kPdoInvalid | cob_id, 4));
  {
    const Cia402Fault keep = fault_;
    const Error e = sdo_write(d, comm, 2, type, 1);
    if (e == Error::kSdoAbort && type_fallback && type >= 254 &&
        sdo_.reply().value == abort_code::kValueRange) {
      // Event-driven refused: every SYNC instead (costs a frame per cycle, counted below).
      fault_ = keep;
      type = 1;
      ASLPD_TRY(sdo_write(d, comm, 2, type, 1));
      add_note(d, comm, 2, NoteKind::kStatuswordEverySync, 1.0, 0.0);
    } else if (e != Error::kNone) {
      return e;
    }
  }
  if ((cob_id & 0x780u) == cob::kRpdo1) {
    ASLPD_TRY(sdo_write(d, comm, 5, static_cast<std::uint32_t>(std::lround(cfg_.rpdo_timeout_s * 1e3)), 2));
  }
  const Cia402Fault keep = fault_;
  const Error e = sdo_write(d, map, 0, 0, 1);
  if (e == Error::kSdoAbort && sdo_.reply().value == abort_code::kReadOnly) {
    // A static mapping: what the drive sends (expects) is what it holds; read it.
    fault_ = keep;
    std::uint32_t n = 0;
    ASLPD_TRY(sdo_read(d, map, 0, n));
    std::uint32_t held[kMaxPdoEntries]{};
    const bool too_many = n > static_cast<std::uint32_t>(kMaxPdoEntries);
    for (std::uint32_t i = 0; !too_many && i < n; ++i) {
      ASLPD_TRY(sdo_read(d, map, static_cast<std::uint8_t>(i + 1), held[i]));
    }
    if (too_many || !layout_from_entries(held, static_cast<int>(n), cob_id, type, true, out)) {
      fail(Error::kPdoMappingFixed, d);
      fault_.index = map;
      fault_.sub = 0xFF;  // not a mapping at all (> 8 entries or > 64 bits)
      fault_.value = static_cast<double>(n);
      return Error::kPdoMappingFixed;
    }
    add_note(d, map, 0, NoteKind::kFixedMapping, static_cast<double>(n));
  } else {
    if (e != Error::kNone) return e;
    for (int i = 0; i < count; ++i) {
      ASLPD_TRY(sdo_write(d, map, static_cast<std::uint8_t>(i + 1), entries[i], 4));
    }
    ASLPD_TRY(sdo_write(d, map, 0, static_cast<std::uint32_t>(count), 1));
    (void)layout_from_entries(entries, count, cob_id, type, false, out);
  }
  ASLPD_TRY(sdo_write(d, comm, 1, cob_id, 4));
  return Error::kNone;
}

Error Cia402Hal::plan_pdos(int d) {
  const DriveConfig& dc = cfg_.drive[d];
  const std::uint8_t n = dc.node_id;
  // brake_control: 0x60FE:01 (the brake bit) as RPDO1's third entry (brake_pdo.cpp).
  const std::uint32_t rpdo[] = {map_entry(0x6040, 0, 16), map_entry(0x6071, 0, 16),
                                map_entry(0x60FE, 1, 32)};
  const std::uint32_t tpdo1[] = {map_entry(0x6064, 0, 32), map_entry(0x606C, 0, 32)};
  const std::uint32_t tpdo2[] = {map_entry(0x6041, 0, 16)};
  PdoPlan p{};
  if (const Error e = setup_pdo(d, 0x1400, 0x1600, cob::kRpdo1 + n, 1, rpdo,
                                dc.brake_control ? 3 : 2, false, p.rpdo);
      e != Error::kNone) {
    return brake_mapping_error(d, e);  // brake policy (brake_pdo.cpp): names the brake entry
  }
  ASLPD_TRY(setup_pdo(d, 0x1800, 0x1A00, cob::kTpdo1 + n, 1, tpdo1, 2, false, p.tpdo[0]));
  ASLPD_TRY(setup_pdo(d, 0x1801, 0x1A01, cob::kTpdo2 + n, cfg_.statusword_cyclic ? 1 : 255, tpdo2, 1,
                      true, p.tpdo[1]));
  const PlanCheck c = plan_locate(p, !dc.velocity_from_position, dc.brake_control);
  if (c.problem == PlanProblem::kOk && dc.brake_control && p.brake.pdo < 0) {
    return brake_mapping_error(d, Error::kBrakeNotMappable);  // a fixed RPDO1 without it
  }
  if (c.problem != PlanProblem::kOk) {
    fail(Error::kPdoMappingFixed, d);
    fault_.index = c.index;
    fault_.sub = static_cast<std::uint8_t>(c.problem);
    fault_.value = static_cast<double>(c.bits);
    return Error::kPdoMappingFixed;
  }
  const int extra = plan_bits_per_cycle(p) - plan_bits_per_cycle(plan_[d]);
  plan_[d] = p;
  for (int i = 0; i < note_count_; ++i) {
    Cia402Note& x = notes_[i];
    if (x.drive == d && x.kind == NoteKind::kStatuswordEverySync) x.config_value = extra;
  }
  // The drives after d still count with the layout configure() assumed.
  const BusLoad load = plan_bus_load(plan_, cfg_.drives, period_s_, cfg_.bitrate_bps,
                                     cfg_.master_heartbeat_period_s);
  if (load.load > cfg_.max_bus_load && !cfg_.bus_load_unchecked_for_test) {  // tests only
    fail(Error::kConfigBusLoad, d);
    fault_.value = load.load;
    fault_.limit = cfg_.max_bus_load;
    fault_.abort_code = static_cast<std::uint32_t>(load.bits_per_cycle);
    return Error::kConfigBusLoad;
  }
  load_ = load;
  return Error::kNone;
}

void Cia402Hal::on_malformed(int d, const Frame& f) {
  ++counters_.malformed;
  if (running_ && ++malformed_[d] > cfg_.drive[d].malformed_frames_allowed && fault_.error == Error::kNone) {
    fail(Error::kMalformedFrames, d);
    fault_.tick = sync_sent_;
    fault_.value = static_cast<double>(f.id);
    fault_.limit = static_cast<double>(f.len);
  }
}

void Cia402Hal::on_tpdo(int d, int k, const Frame& f) {
  TpdoValues v{};
  if (decode_tpdo(plan_[d], k, f, v) != Parse::kOk) {
    on_malformed(d, f);
    return;
  }
  if (v.has_statusword) {
    // Event-driven or every SYNC alike: any statusword but "operation enabled" during a run
    // is a fault (a synchronous one simply repeats "operation enabled" every SYNC).
    ++counters_.statuswords_received;
    const PowerState st = power_.observe(d, v.statusword);  // kept, info().state set
    if (running_ && st != PowerState::kOperationEnabled && fault_.error == Error::kNone) {
      const bool faulted = st == PowerState::kFault || st == PowerState::kFaultReactionActive;
      fail(faulted ? Error::kDriveFault : Error::kLeftOperation, d);
      fault_.tick = sync_sent_;
      fault_.statusword = v.statusword;
      fault_.state = st;
    }
  }
  if (!v.has_feedback) return;
  if (late_drain_) {
    // Of a SYNC whose window has passed (cycle.cpp): never feedback for the next one.
    ++counters_.tpdo_late_dropped;
    return;
  }
  const std::uint32_t bit = 1u << d;
  if ((got_mask_ & bit) != 0 || sync_sent_ < 0) {
    ++counters_.stale_or_duplicate;
    return;
  }
  tpdo_[d].position = v.position;
  tpdo_[d].velocity = v.has_velocity ? v.velocity : 0;  // velocity_from_position without 0x606C
  got_mask_ |= bit;
  ++counters_.tpdos_received;
}


}  // namespace aslpd::cia402
