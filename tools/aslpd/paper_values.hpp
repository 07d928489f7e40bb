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

// Section 4.2 (five-bar parallel robot), stated in the text for Figs. 6 and 7:
// "at the initial iteration", "after four iterations", "after eight iterations".
// We read those as iterations 0, 4 and 8 (the iteration numbered 4 is the
// fifth run, but "after four iterations" of learning has beta(4) = 8 applied:
// the same reading as Table 1, whose columns are iterations 0, 2, .., 8).
namespace aslpd::paper {

inline constexpr int kFiveBarIterations[3] = {0, 4, 8};
// [row][column]: rows max|e1|, max|e2| (rad), max|e1'|, max|e2'| (rad/s) of the
// two actuators (phi1 at O1, phi4 at O2 in docs/fivebar.md).
inline constexpr double kFiveBar[4][3] = {
    {0.11, 0.08, 0.0003},
    {0.38, 0.05, 0.0008},
    {1.17, 0.15, 0.0046},
    {2.68, 0.14, 0.0102},
};
inline constexpr const char* kFiveBarRows[4] = {"max|e1| rad", "max|e2| rad", "max|e1'| rad/s",
                                                "max|e2'| rad/s"};

}  // namespace aslpd::paper
