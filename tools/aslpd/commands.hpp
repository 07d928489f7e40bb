// Subcommands of the aslpd CLI. Each registers itself on the app and, when
// parsed, stores the work to run in `action` (run after parsing succeeds).
// Exit codes: 0 ok, 1 I/O error (output files), 2 usage or config error,
// 3 fault during a run (safe stop requested), 4 hardware or bus not available.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>

namespace aslpd::cli {

using Action = std::function<int()>;

void register_reproduce(CLI::App& app, Action& action);

}  // namespace aslpd::cli
