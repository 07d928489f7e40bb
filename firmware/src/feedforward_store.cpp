#include "aslpd/feedforward_store.hpp"

namespace aslpd {

Code FeedforwardStore::configure(std::span<double> storage, std::size_t capacity_ticks,
                                 int joints, int banks) {
  if (joints < 1 || joints > kMaxJoints) return Code::kConfigJointCount;
  if (capacity_ticks == 0 || banks < 2 || banks > kMaxBanks) return Code::kConfigCapacity;
  if (storage.size() < required_doubles(capacity_ticks, joints, banks)) {
    return Code::kConfigCapacity;
  }
  storage_ = storage;
  capacity_ticks_ = capacity_ticks;
  joints_ = joints;
  banks_ = banks;
  write_bank_ = 0;
  read_bank_ = -1;
  read_length_ = 0;
  write_length_ = 0;
  written_ = 0;
  writing_ = false;
  committed_ = 0;
  return Code::kOk;
}

double* FeedforwardStore::bank_ptr(int bank, Tick k) const {
  const std::size_t offset =
      (static_cast<std::size_t>(bank) * capacity_ticks_ + static_cast<std::size_t>(k)) *
      static_cast<std::size_t>(joints_);
  return storage_.data() + offset;
}

Code FeedforwardStore::begin_iteration(std::size_t length_ticks) {
  if (banks_ == 0) return Code::kConfigNotConfigured;
  if (length_ticks == 0 || length_ticks > capacity_ticks_) return Code::kConfigCapacity;
  write_length_ = length_ticks;
  written_ = 0;
  writing_ = true;
  return Code::kOk;
}

Code FeedforwardStore::write(Tick k, const JointVector& torque_Nm) {
  if (!writing_) return Code::kConfigState;
  if (k < 0 || static_cast<std::size_t>(k) >= write_length_) return Code::kStoreOverflow;
  // In-order writes keep commit()'s completeness check O(1).
  if (static_cast<std::size_t>(k) != written_) return Code::kConfigState;
  double* dst = bank_ptr(write_bank_, k);
  for (int i = 0; i < joints_; ++i) dst[i] = torque_Nm(i);
  ++written_;
  return Code::kOk;
}

void FeedforwardStore::read(Tick k, JointVector& out_Nm) const {
  out_Nm.setZero(joints_);
  if (read_bank_ < 0 || k < 0 || static_cast<std::size_t>(k) >= read_length_) return;
  const double* src = bank_ptr(read_bank_, k);
  for (int i = 0; i < joints_; ++i) out_Nm(i) = src[i];
}

Code FeedforwardStore::commit() {
  if (!writing_ || written_ != write_length_) return Code::kConfigState;
  read_bank_ = write_bank_;
  read_length_ = write_length_;
  write_bank_ = (write_bank_ + 1) % banks_;
  writing_ = false;
  ++committed_;
  return Code::kOk;
}

std::span<const double> FeedforwardStore::previous_profile() const {
  if (read_bank_ < 0) return {};
  return {bank_ptr(read_bank_, 0), read_length_ * static_cast<std::size_t>(joints_)};
}

std::span<double> FeedforwardStore::previous_profile_mutable() {
  if (read_bank_ < 0) return {};
  return {bank_ptr(read_bank_, 0), read_length_ * static_cast<std::size_t>(joints_)};
}

Code FeedforwardStore::load_previous(std::span<const double> samples, std::size_t length_ticks) {
  if (banks_ == 0) return Code::kConfigNotConfigured;
  if (writing_) return Code::kConfigState;
  if (length_ticks == 0 || length_ticks > capacity_ticks_ ||
      samples.size() != length_ticks * static_cast<std::size_t>(joints_)) {
    return Code::kConfigCapacity;
  }
  double* dst = bank_ptr(write_bank_, 0);
  for (std::size_t i = 0; i < samples.size(); ++i) dst[i] = samples[i];
  write_length_ = length_ticks;
  written_ = length_ticks;
  writing_ = true;
  return commit();
}

void FeedforwardStore::abort() {
  writing_ = false;
  written_ = 0;
}

}  // namespace aslpd
