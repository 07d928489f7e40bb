// `aslpd decode LOG [--nodes 1,2] [--json]`: a `candump -L` log (tools/canlog) printed as
// CANopen / CiA 402 and sim-protocol frames, one line per frame (docs/decode.md).
// Exit 0 every line read, 1 the log cannot be opened, 2 usage error or malformed lines
// (each reported on stderr with its line number, skipped, counted).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "aslpd/canlog/candump_reader.hpp"
#include "aslpd/canlog/canopen_decode.hpp"
#include "commands.hpp"

namespace aslpd::cli {

namespace {

struct DecodeOptions {
  std::string log;
  std::vector<int> nodes;
  bool json = false;
};

int decode(const DecodeOptions& o) {
  std::ifstream file;
  std::istream* in = &std::cin;
  const std::string name = o.log == "-" ? "<stdin>" : o.log;
  if (o.log != "-") {
    file.open(o.log, std::ios::binary);
    if (!file) {
      std::fprintf(stderr, "aslpd decode: cannot open %s\n", o.log.c_str());
      return 1;
    }
    in = &file;
  }
  canlog::NodeSet nodes;
  for (int n : o.nodes) nodes.set(static_cast<std::size_t>(n));
  const bool filter = !o.nodes.empty();
  canlog::Reader reader(*in, name);
  canlog::Record r;
  canlog::ParseError err;
  std::uint64_t shown = 0, filtered = 0, unfit = 0;
  std::map<std::string, std::uint64_t> per_service;
  for (;;) {
    const canlog::Reader::Result res = reader.next(r, err);
    if (res == canlog::Reader::Result::kEnd) break;
    if (res == canlog::Reader::Result::kMalformed) {
      std::fprintf(stderr, "%s\n", err.message.c_str());
      continue;
    }
    const canlog::Decoded d = canlog::decode_frame(r.frame);
    if (!canlog::passes(d, nodes, filter)) {
      ++filtered;
      continue;
    }
    ++shown;
    ++per_service[d.service];
    unfit += d.malformed ? 1 : 0;
    const std::string line = o.json ? canlog::json_line(r, d) : canlog::text_line(r, d);
    std::fwrite(line.data(), 1, line.size(), stdout);
    std::fputc('\n', stdout);
  }
  const canlog::Counters& c = reader.counters();
  std::string services;
  for (const auto& [s, n] : per_service)
    services += (services.empty() ? "" : ", ") + s + " " + std::to_string(n);
  std::fprintf(stderr,
               "decode: %s: %llu lines, %llu frames (%llu shown, %llu filtered by --nodes), %llu "
               "malformed lines, %llu blank; %llu frames do not fit their service\n",
               name.c_str(), static_cast<unsigned long long>(c.lines),
               static_cast<unsigned long long>(c.frames), static_cast<unsigned long long>(shown),
               static_cast<unsigned long long>(filtered),
               static_cast<unsigned long long>(c.malformed),
               static_cast<unsigned long long>(c.blank), static_cast<unsigned long long>(unfit));
  if (!services.empty()) std::fprintf(stderr, "decode: shown by service: %s\n", services.c_str());
  if (in->bad()) {
    std::fprintf(stderr, "aslpd decode: read error on %s\n", name.c_str());
    return 1;
  }
  return c.malformed == 0 ? 0 : 2;
}

}  // namespace

void register_decode(CLI::App& app, Action& action) {
  CLI::App* cmd = app.add_subcommand(
      "decode", "print a candump -L log as CANopen / CiA 402 and sim-protocol frames");
  auto o = std::make_shared<DecodeOptions>();
  cmd->add_option("LOG", o->log, "candump -L log file ('-' for stdin)")->required();
  cmd->add_option("--nodes", o->nodes, "show only frames of these node ids (and SYNC, NMT to all)")
      ->delimiter(',')
      ->check(CLI::Range(1, 127));
  cmd->add_flag("--json", o->json, "one JSON object per line instead of text");
  cmd->footer(
      "Examples:\n"
      "  candump -L vcan0 > bus.log      # record (can-utils)\n"
      "  aslpd decode bus.log\n"
      "  aslpd decode bus.log --nodes 2 --json\n"
      "Exit codes: 0 ok, 1 cannot read LOG, 2 usage error or malformed lines (reported, skipped)");
  cmd->callback([&action, o] { action = [o] { return decode(*o); }; });
}

}  // namespace aslpd::cli
