// Shared by the profile tests: a header and samples whose values encode the
// generation, so a file mixing two saves is recognisable.
#pragma once

#include <string>
#include <vector>

#include "aslpd/profile/profile.hpp"

namespace aslpd::profile::testing {

inline ProfileHeader make_header(std::int64_t iteration, std::uint64_t samples = 20000) {
  ProfileHeader h{};
  h.joints = 2;
  h.samples = samples;
  h.rate_hz = 4000.0;
  h.duration_s = static_cast<double>(samples) / 4000.0;
  h.iteration = iteration;
  h.kp0_Nm_per_rad[0] = 20.0;
  h.kp0_Nm_per_rad[1] = 10.0;
  h.kd0_Nm_s_per_rad[0] = 20.0;
  h.kd0_Nm_s_per_rad[1] = 10.0;
  h.schedule_cap = 1e300;
  h.reference_hash = 0x1234;
  h.calibration_hash = 0x5678;
  return h;
}

// Every sample of generation g is g + k * 1e-6 (tick k): a mix of two
// generations, or a shifted block, breaks the pattern.
inline std::vector<double> make_samples(std::int64_t g, std::uint64_t samples = 20000) {
  std::vector<double> s(samples * 2);
  for (std::size_t i = 0; i < s.size(); ++i) s[i] = static_cast<double>(g) + 1e-6 * static_cast<double>(i / 2);
  return s;
}

inline bool consistent(const ProfileHeader& h, const std::vector<double>& s) {
  if (s.size() != h.samples * 2) return false;
  const std::vector<double> want = make_samples(h.iteration, h.samples);
  return s == want;
}

}  // namespace aslpd::profile::testing
