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
// `plant`: the virtual plant process (sim protocol on a CAN interface).
void register_plant(CLI::App& app, Action& action);
void register_validate(CLI::App& app, Action& action);
void register_run(CLI::App& app, Action& action);
// `reproduce parallel` (five-bar, Section 4.2); called from register_reproduce.
void register_reproduce_parallel(CLI::App& reproduce, Action& action);
// `report`: runs both studies and writes the paper's figures and tables.
void register_report(CLI::App& app, Action& action);
// `decode LOG`: a candump -L log as CANopen / CiA 402 and sim-protocol text (docs/decode.md).
void register_decode(CLI::App& app, Action& action);
// `bus-emulator A B`: a classic CAN bus with frame time and arbitration between two interfaces.
void register_bus_emulator(CLI::App& app, Action& action);

}  // namespace aslpd::cli
