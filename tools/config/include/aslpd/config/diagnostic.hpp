// A located problem found while loading a configuration or trajectory file.
#pragma once

#include <string>

namespace aslpd::config {

// line/column are 1-based; 0 when not tied to a place in a file.
struct Diagnostic {
  std::string file;
  int line = 0;
  int column = 0;
  std::string key;      // dotted key path, e.g. "controller.kp0_Nm_per_rad[1]", or a CSV column
  std::string message;  // what was expected / what is wrong
  bool warning = false;
  // "file:line:column: error: key: message"
  std::string format() const;
  // As the CLI prints it: format() for an error; "aslpd: warning: file:line:column: key:
  // message" for a warning (a run goes ahead, the line says which program is warning).
  std::string format_cli() const;
};

}  // namespace aslpd::config
