// Fixed-capacity types of the control core. Every vector has runtime size
// n <= kMaxJoints with storage inline (Eigen's fixed *max* sizes): no heap,
// ever. Memory: kMaxJoints doubles + one index per JointVector.
#pragma once

#include <Eigen/Core>
#include <cstdint>

namespace aslpd {

// Largest joint count the core supports; chosen at compile time because the
// benchmarks go up to 12 joints. Raising it costs 8 bytes per joint per vector.
inline constexpr int kMaxJoints = 12;

using JointVector = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kMaxJoints, 1>;

using Tick = std::int64_t;

}  // namespace aslpd
