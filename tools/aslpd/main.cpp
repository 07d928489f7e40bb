// aslpd: the command-line front end. One program, subcommands (see commands.hpp):
//   reproduce serial   the paper's Table 1 (Section 4.1) over the in-process plant
//   reproduce parallel the five-bar study (Section 4.2, Figs. 6-8)
//   report             both studies as figures (gnuplot) and tables in one folder
//   decode LOG         a candump -L log as CANopen / CiA 402 text
// Exit codes (commands.hpp): 0 ok, 1 I/O, 2 usage/config, 3 fault in a run, 4 no hardware.
#include <CLI/CLI.hpp>
#include <cstdio>

#include "commands.hpp"

int main(int argc, char** argv) {
  CLI::App app{"aslpd: ASL-PD iterative learning joint controller"};
  app.set_version_flag("--version", "aslpd " ASLPD_VERSION);
  app.require_subcommand(1);
  aslpd::cli::Action action;
  aslpd::cli::register_reproduce(app, action);
  aslpd::cli::register_plant(app, action);
  aslpd::cli::register_report(app, action);
  aslpd::cli::register_validate(app, action);
  aslpd::cli::register_run(app, action);
  aslpd::cli::register_decode(app, action);
  aslpd::cli::register_bus_emulator(app, action);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "aslpd: error: %s (see --help)\n", e.what());
    return 2;
  }
  return action ? action() : 2;
}
