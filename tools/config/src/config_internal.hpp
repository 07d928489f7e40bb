// Between the schema reader and the cross-field checks.
#pragma once

#include <vector>

#include "aslpd/config/config.hpp"
#include "yaml_reader.hpp"

namespace aslpd::config::detail {

// Runs after the schema pass found no error: joint counts agree, node ids are
// unique, the rate fits the bus and the feedforward capacity, the schedule
// and limits are valid for the firmware, the trajectory file loads. `limits`
// are controller.limits as read (empty when not given).
void check_config(Context& ctx, const std::vector<JointLimits>& limits, LoadResult& res);

// cia402: each joint's `eds` file read and the joint checked against it (config_eds.cpp);
// problems located at joints[i].eds.
void check_eds(Context& ctx, const Config& cfg);

}  // namespace aslpd::config::detail
