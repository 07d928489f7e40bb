// The feedforward torque store: a ring of B >= 2 banks, each holding one
// iteration's per-tick torque vectors. Bank roles rotate at commit():
// the bank just written becomes the read bank (iteration j-1 for the next
// iteration), and the oldest bank is reused for writing. abort() discards
// the write bank and leaves the read bank untouched (no swap on abort).
//
// What is stored: the commanded torque after every limit (what the plant was
// really sent), at the index of the tick whose state produced it, never the
// tick at which a delayed drive applied it, and never a measured torque.
//
// Memory: the caller hands in storage of banks * capacity_ticks * joints
// doubles (see required_doubles); the store never allocates. Cost: write()
// and read() are O(n) copies with O(1) index arithmetic; commit/abort O(1).
#pragma once

#include <cstddef>
#include <span>

#include "aslpd/hal/fault.hpp"
#include "aslpd/types.hpp"

namespace aslpd {

inline constexpr int kMaxBanks = 3;

class FeedforwardStore {
 public:
  static constexpr std::size_t required_doubles(std::size_t capacity_ticks, int joints,
                                                int banks) {
    return capacity_ticks * static_cast<std::size_t>(joints) * static_cast<std::size_t>(banks);
  }

  // Errors: kConfigJointCount, kConfigCapacity (zero ticks, banks outside
  // 2..kMaxBanks, storage smaller than required_doubles).
  Code configure(std::span<double> storage, std::size_t capacity_ticks, int joints, int banks = 2);

  // Starts writing iteration `length_ticks` long. kConfigCapacity if it does
  // not fit. Resets the write cursor; the read bank is unchanged.
  Code begin_iteration(std::size_t length_ticks);
  // Stores torque for tick k of the iteration in progress. Ticks must come in
  // order 0, 1, 2, ... (the executive's order); kStoreOverflow past the length.
  Code write(Tick k, const JointVector& torque_Nm);
  // Feedforward for tick k: the previous committed iteration's torque, or zero
  // when nothing has been committed yet (T^{-1} = 0) or k is past its length.
  void read(Tick k, JointVector& out_Nm) const;
  // Ends a complete iteration: the write bank becomes the read bank.
  // kConfigState if not every tick of the iteration was written.
  Code commit();
  // Ends an aborted iteration: the written data is dropped, no swap.
  void abort();

  // The last committed profile, tick-major: sample k of joint i at
  // [k * joints + i]; previous_length() ticks. Empty before the first commit.
  // For persistence (a non-real-time thread copies it between iterations).
  std::span<const double> previous_profile() const;
  // The same, writable: for between-iteration shaping (Q-filter, clamp).
  std::span<double> previous_profile_mutable();
  int joints() const { return joints_; }
  // Installs a profile (e.g. loaded from disk) as the last committed one:
  // copied into the write bank and committed. length_ticks * joints samples,
  // tick-major. Errors: kConfigState while an iteration is being written,
  // kConfigCapacity when it does not fit or the sizes disagree.
  Code load_previous(std::span<const double> samples, std::size_t length_ticks);

  bool has_previous() const { return read_bank_ >= 0; }
  std::size_t previous_length() const { return read_length_; }
  std::size_t capacity_ticks() const { return capacity_ticks_; }
  int committed_iterations() const { return committed_; }

 private:
  double* bank_ptr(int bank, Tick k) const;

  std::span<double> storage_{};
  std::size_t capacity_ticks_ = 0;
  int joints_ = 0;
  int banks_ = 0;
  int write_bank_ = 0;
  int read_bank_ = -1;
  std::size_t read_length_ = 0;
  std::size_t write_length_ = 0;
  std::size_t written_ = 0;
  bool writing_ = false;
  int committed_ = 0;
};

}  // namespace aslpd
