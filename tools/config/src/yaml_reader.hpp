// Strict reading of a yaml-cpp tree: every map is walked once to find
// duplicate keys (yaml-cpp 0.7 keeps both entries and operator[] returns the
// first, silently) and unknown keys; typed getters refuse the wrong type,
// quoted numbers, NaN and out-of-range values. Every problem becomes a
// Diagnostic located at the offending node (file:line:column, 1-based).
#pragma once

#include <yaml-cpp/yaml.h>

#include <cstdint>
#include <initializer_list>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "aslpd/config/diagnostic.hpp"

namespace aslpd::config::detail {

// An interval for a number, with how it is spelled in messages.
struct Range {
  double lo;
  double hi;
  bool lo_open = false;  // lo itself excluded
  bool hi_open = false;
  bool allow_inf = false;  // +/-.inf accepted (a limit switched off)
  std::string describe() const;
};

inline Range positive(double hi = 1e12) { return Range{0.0, hi, true, false, false}; }

class Context {
 public:
  Context(std::string file, std::vector<Diagnostic>& out) : file_(std::move(file)), out_(out) {}
  void error(const YAML::Mark& at, const std::string& key, const std::string& message);
  void error_at(int line, int column, const std::string& key, const std::string& message);
  void warning(const YAML::Mark& at, const std::string& key, const std::string& message);
  void warning_at(int line, int column, const std::string& key, const std::string& message);
  const std::string& file() const { return file_; }
  // Where each key path was read (1-based line, column), for cross-field checks
  // that run after the tree is gone. locate() falls back to the nearest parent.
  void note(const std::string& key, const YAML::Mark& at);
  std::pair<int, int> locate(const std::string& key) const;
  int errors() const { return errors_; }

  bool number(const YAML::Node& n, const std::string& key, const Range& r, double& out);
  bool integer(const YAML::Node& n, const std::string& key, std::int64_t lo, std::int64_t hi,
               std::int64_t& out);
  bool boolean(const YAML::Node& n, const std::string& key, bool& out);
  bool string(const YAML::Node& n, const std::string& key, std::string& out);
  // One of `choices`; out is its index.
  bool choice(const YAML::Node& n, const std::string& key,
              std::initializer_list<const char*> choices, int& out);
  bool number_list(const YAML::Node& n, const std::string& key, const Range& r,
                   std::vector<double>& out);

 private:
  bool plain_scalar(const YAML::Node& n, const std::string& key, const char* expected);
  std::string file_;
  std::vector<Diagnostic>& out_;
  std::map<std::string, std::pair<int, int>> marks_;
  int errors_ = 0;
};

// One YAML mapping, checked on construction: not a map, duplicate keys and
// keys outside `allowed` are reported there.
class MapReader {
 public:
  MapReader(Context& ctx, const YAML::Node& node, std::string map_path,
            std::initializer_list<const char*> allowed);
  bool valid() const { return valid_; }
  bool has(const char* key) const;
  // The first entry with this key; an undefined node when absent.
  YAML::Node get(const char* key) const;
  // Like get(), and reports a missing key at the map.
  YAML::Node require(const char* key);
  std::string path(const char* key) const;
  const YAML::Mark& mark() const { return mark_; }
  Context& ctx() { return ctx_; }

  // Typed optional/required values; `out` keeps its default when absent.
  bool opt_number(const char* key, const Range& r, double& out);
  bool req_number(const char* key, const Range& r, double& out);
  bool opt_int(const char* key, std::int64_t lo, std::int64_t hi, std::int64_t& out);
  bool opt_int(const char* key, int lo, int hi, int& out);
  bool req_int(const char* key, int lo, int hi, int& out);
  bool opt_bool(const char* key, bool& out);
  bool opt_string(const char* key, std::string& out);
  bool req_string(const char* key, std::string& out);
  bool opt_choice(const char* key, std::initializer_list<const char*> choices, int& out);
  bool req_choice(const char* key, std::initializer_list<const char*> choices, int& out);

 private:
  Context& ctx_;
  std::string path_;
  YAML::Mark mark_{};
  bool valid_ = false;
  std::vector<std::pair<std::string, YAML::Node>> entries_;  // first occurrence of each key
};

}  // namespace aslpd::config::detail
