// Fuzz target: the trajectory-file loader (tools/config parse_trajectory_csv)
// on arbitrary text, any joint count. When it accepts a file, the reference
// that plays it is configured and sampled inside, at and past the end.
// Invariants: accepted data is uniform (dt > 0, finite), has 1..kMaxJoints
// joints, the three columns have the same length, and every sample is finite.
#include <cmath>
#include <string>
#include <vector>

#include "aslpd/config/trajectory.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  aslpd::config::TrajectoryFileConfig cfg{};
  cfg.path = "fuzz.csv";
  aslpd::config::TrajectoryData out;
  std::vector<aslpd::config::Diagnostic> diags;
  const bool ok = aslpd::config::parse_trajectory_csv(text, "fuzz.csv", cfg, 0, out, diags);
  for (const auto& d : diags) (void)d.format();
  if (!ok) return 0;
  ASLPD_FUZZ_CHECK(out.joints >= 1 && out.joints <= aslpd::kMaxJoints);
  ASLPD_FUZZ_CHECK(out.dt_s > 0.0 && std::isfinite(out.dt_s));
  ASLPD_FUZZ_CHECK(out.q_rad.size() == out.qdot_rad_s.size() &&
                   out.q_rad.size() == out.qddot_rad_s2.size());
  ASLPD_FUZZ_CHECK(out.rows() >= 2);
  aslpd::config::SampledReference ref;
  ASLPD_FUZZ_CHECK(ref.configure(out));
  aslpd::ReferenceSample s{};
  const double tf = out.duration_s();
  for (const double t : {0.0, 0.37 * out.dt_s, 0.5 * tf, tf, tf + 1.0}) {
    ref.sample(t, s);
    for (int i = 0; i < out.joints; ++i) {
      ASLPD_FUZZ_CHECK(std::isfinite(s.q_rad(i)) && std::isfinite(s.qdot_rad_s(i)) &&
                       std::isfinite(s.qddot_rad_s2(i)));
    }
  }
  return 0;
}
