// Subcommands of the aslpd CLI. Each registers itself on the app and, when
// parsed, stores the work to run in `action` (run after parsing succeeds).
// Exit codes: 0 ok, 1 run failed (fault or I/O), 2 usage or bad arguments.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>

namespace aslpd::cli {

using Action = std::function<int()>;

void register_reproduce(CLI::App& app, Action& action);

}  // namespace aslpd::cli
