// Published figures of Ouyang, Zhang & Gupta (2006), Table 1 (serial arm).
// These are the paper's numbers, the yardstick we compare against; nothing
// here is computed by our code.
#pragma once

namespace aslpd::paper {

inline constexpr int kTable1Iterations[5] = {0, 2, 4, 6, 8};
// [row][column]: rows max|e1|, max|e2| (rad), max|e1'|, max|e2'| (rad/s).
inline constexpr double kTable1[4][5] = {
    {1.6837, 0.4493, 0.0433, 0.0041, 0.0011},
    {0.5833, 0.1075, 0.0122, 0.0014, 3.01e-4},
    {1.9596, 0.7835, 0.1902, 0.0657, 0.0385},
    {1.5646, 0.2534, 0.0523, 0.0191, 0.0111},
};
inline constexpr const char* kTable1Rows[4] = {"max|e1| rad", "max|e2| rad", "max|e1'| rad/s",
                                               "max|e2'| rad/s"};

}  // namespace aslpd::paper
