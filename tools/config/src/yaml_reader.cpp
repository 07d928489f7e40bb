#include "yaml_reader.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>

namespace aslpd::config {

std::string Diagnostic::format() const {
  std::string s = file;
  if (line > 0) {
    char buf[48];  // snprintf: GCC 12 reports a false -Wrestrict on "x" + to_string()
    std::snprintf(buf, sizeof buf, ":%d:%d", line, column);
    s += buf;
  }
  s += warning ? ": warning: " : ": error: ";
  if (!key.empty()) s += key + ": ";
  return s + message;
}

std::string Diagnostic::format_cli() const {
  if (!warning) return format();
  std::string s = "aslpd: warning: " + file;
  if (line > 0) {
    char buf[48];
    std::snprintf(buf, sizeof buf, ":%d:%d", line, column);
    s += buf;
  }
  s += ": ";
  if (!key.empty()) s += key + ": ";
  return s + message;
}

namespace detail {

namespace {

std::string fmt(double v) {
  if (std::isinf(v)) return v > 0 ? ".inf" : "-.inf";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

// What a node is, for "got ..." in messages.
std::string describe(const YAML::Node& n) {
  if (n.IsNull()) return "nothing (null)";
  if (n.IsSequence()) return "a list";
  if (n.IsMap()) return "a map";
  if (n.Tag() == "!") return "the quoted string \"" + n.Scalar() + "\"";
  return "'" + n.Scalar() + "'";
}

bool parse_double(const std::string& s, double& out) {
  if (s == ".inf" || s == ".Inf" || s == ".INF" || s == "+.inf" || s == "+.Inf" || s == "+.INF") {
    out = std::numeric_limits<double>::infinity();
    return true;
  }
  if (s == "-.inf" || s == "-.Inf" || s == "-.INF") {
    out = -std::numeric_limits<double>::infinity();
    return true;
  }
  if (s == ".nan" || s == ".NaN" || s == ".NAN") {
    out = std::numeric_limits<double>::quiet_NaN();
    return true;
  }
  // Decimal only: no hex floats, no "inf"/"nan" spellings from_chars would take.
  if (s.empty() || s.find_first_not_of("0123456789+-.eE") != std::string::npos) return false;
  const char* b = s.data();
  const char* e = b + s.size();
  if (*b == '+') ++b;
  const auto r = std::from_chars(b, e, out);
  return r.ec == std::errc{} && r.ptr == e;
}

}  // namespace

std::string Range::describe() const {
  std::string s = std::string(lo_open ? "(" : "[") + fmt(lo) + ", " + fmt(hi) + (hi_open ? ")" : "]");
  if (allow_inf) s += " or .inf";
  return s;
}

void Context::error(const YAML::Mark& at, const std::string& key, const std::string& message) {
  error_at(at.is_null() ? 0 : at.line + 1, at.is_null() ? 0 : at.column + 1, key, message);
}

void Context::error_at(int line, int column, const std::string& key, const std::string& message) {
  out_.push_back(Diagnostic{file_, line, column, key, message, false});
  ++errors_;
}

void Context::warning(const YAML::Mark& at, const std::string& key, const std::string& message) {
  out_.push_back(Diagnostic{file_, at.line + 1, at.column + 1, key, message, true});
}

void Context::warning_at(int line, int column, const std::string& key,
                         const std::string& message) {
  out_.push_back(Diagnostic{file_, line, column, key, message, true});
}

void Context::note(const std::string& key, const YAML::Mark& at) {
  if (!at.is_null()) marks_.emplace(key, std::make_pair(at.line + 1, at.column + 1));
}

std::pair<int, int> Context::locate(const std::string& key) const {
  std::string k = key;
  while (!k.empty()) {
    if (const auto it = marks_.find(k); it != marks_.end()) return it->second;
    const auto cut = k.find_last_of(".[");
    if (cut == std::string::npos) break;
    k.resize(cut);
  }
  return {0, 0};
}

bool Context::plain_scalar(const YAML::Node& n, const std::string& key, const char* expected) {
  // A quoted "20" is a string: refusing it catches values pasted from elsewhere.
  if (!n.IsScalar() || n.Tag() == "!") {
    error(n.Mark(), key, std::string("expected ") + expected + ", got " + describe(n));
    return false;
  }
  return true;
}

bool Context::number(const YAML::Node& n, const std::string& key, const Range& r, double& out) {
  if (!plain_scalar(n, key, "a number")) return false;
  double v = 0.0;
  if (!parse_double(n.Scalar(), v)) {
    error(n.Mark(), key, "expected a number in " + r.describe() + ", got " + describe(n));
    return false;
  }
  if (std::isnan(v)) {
    error(n.Mark(), key, "expected a number in " + r.describe() + ", got NaN");
    return false;
  }
  const bool inf_ok = std::isinf(v) && r.allow_inf;
  const bool below = r.lo_open ? !(v > r.lo) : !(v >= r.lo);
  const bool above = r.hi_open ? !(v < r.hi) : !(v <= r.hi);
  if (!inf_ok && (below || above)) {
    error(n.Mark(), key, "expected a number in " + r.describe() + ", got " + n.Scalar());
    return false;
  }
  out = v;
  return true;
}

bool Context::integer(const YAML::Node& n, const std::string& key, std::int64_t lo,
                      std::int64_t hi, std::int64_t& out) {
  // snprintf, not operator+: GCC 12 reports a false -Wrestrict on that chain.
  char buf[64];
  std::snprintf(buf, sizeof buf, "[%lld, %lld]", static_cast<long long>(lo),
                static_cast<long long>(hi));
  const std::string range = buf;
  if (!plain_scalar(n, key, ("an integer in " + range).c_str())) return false;
  const std::string& s = n.Scalar();
  // Decimal digits only: yaml-cpp would read 010 as octal 8.
  const char* b = s.data();
  const char* e = b + s.size();
  if (b != e && *b == '+') ++b;
  std::int64_t v = 0;
  const auto res = std::from_chars(b, e, v);
  if (s.empty() || res.ec != std::errc{} || res.ptr != e) {
    error(n.Mark(), key, "expected an integer in " + range + ", got " + describe(n));
    return false;
  }
  if (v < lo || v > hi) {
    error(n.Mark(), key, "expected an integer in " + range + ", got " + s);
    return false;
  }
  out = v;
  return true;
}

bool Context::boolean(const YAML::Node& n, const std::string& key, bool& out) {
  if (!plain_scalar(n, key, "true or false")) return false;
  const std::string& s = n.Scalar();
  if (s == "true" || s == "True" || s == "TRUE") {
    out = true;
  } else if (s == "false" || s == "False" || s == "FALSE") {
    out = false;
  } else {
    // YAML 1.1's yes/no/on/off are refused: `no` as a country code is a classic.
    error(n.Mark(), key, "expected true or false, got " + describe(n));
    return false;
  }
  return true;
}

bool Context::string(const YAML::Node& n, const std::string& key, std::string& out) {
  if (!n.IsScalar() || n.Scalar().empty()) {
    error(n.Mark(), key, "expected a non-empty string, got " + describe(n));
    return false;
  }
  out = n.Scalar();
  return true;
}

bool Context::choice(const YAML::Node& n, const std::string& key,
                     std::initializer_list<const char*> choices, int& out) {
  std::string list;
  for (const char* c : choices) list += (list.empty() ? "" : " | ") + std::string(c);
  if (!n.IsScalar()) {
    error(n.Mark(), key, "expected one of " + list + ", got " + describe(n));
    return false;
  }
  int i = 0;
  for (const char* c : choices) {
    if (n.Scalar() == c) {
      out = i;
      return true;
    }
    ++i;
  }
  error(n.Mark(), key, "expected one of " + list + ", got " + describe(n));
  return false;
}

bool Context::number_list(const YAML::Node& n, const std::string& key, const Range& r,
                          std::vector<double>& out) {
  if (!n.IsSequence()) {
    error(n.Mark(), key, "expected a list of numbers in " + r.describe() + ", got " + describe(n));
    return false;
  }
  out.clear();
  bool good = true;
  for (std::size_t i = 0; i < n.size(); ++i) {
    double v = 0.0;
    const std::string k = key + "[" + std::to_string(i) + "]";
    note(k, n[i].Mark());
    good = number(n[i], k, r, v) && good;
    out.push_back(v);
  }
  return good;
}

MapReader::MapReader(Context& ctx, const YAML::Node& node, std::string map_path,
                     std::initializer_list<const char*> allowed)
    : ctx_(ctx), path_(std::move(map_path)) {
  if (!node.IsDefined()) return;
  mark_ = node.Mark();
  if (!node.IsMap()) {
    ctx_.error(node.Mark(), path_.empty() ? "(top level)" : path_,
               "expected a map of keys, got " + describe(node));
    return;
  }
  valid_ = true;
  std::string list;
  for (const char* a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
  for (auto it = node.begin(); it != node.end(); ++it) {
    const YAML::Node key = it->first;
    if (!key.IsScalar()) {
      ctx_.error(key.Mark(), path_, "keys must be plain names, got " + describe(key));
      continue;
    }
    const std::string& k = key.Scalar();
    bool dup = false;
    for (const auto& [seen, value] : entries_) {
      if (seen == k) {
        (void)value;
        dup = true;
      }
    }
    if (dup) {
      int first_line = 0;
      for (auto jt = node.begin(); jt != it; ++jt) {
        if (jt->first.IsScalar() && jt->first.Scalar() == k) {
          first_line = jt->first.Mark().line + 1;
          break;
        }
      }
      ctx_.error(key.Mark(), path(k.c_str()),
                 "duplicate key (first given at line " + std::to_string(first_line) + ")");
      continue;
    }
    ctx_.note(path(k.c_str()), key.Mark());
    bool known = false;
    for (const char* a : allowed) known = known || k == a;
    if (!known) {
      ctx_.error(key.Mark(), path(k.c_str()), "unknown key (allowed here: " + list + ")");
    }
    entries_.emplace_back(k, it->second);
  }
}

bool MapReader::has(const char* key) const {
  for (const auto& e : entries_) {
    if (e.first == key) return true;
  }
  return false;
}

YAML::Node MapReader::get(const char* key) const {
  for (const auto& e : entries_) {
    if (e.first == key) return e.second;
  }
  return YAML::Node(YAML::NodeType::Undefined);
}

YAML::Node MapReader::require(const char* key) {
  if (valid_ && !has(key)) {
    ctx_.error(mark_, path(key), "missing required key" +
                                     (path_.empty() ? std::string() : " in '" + path_ + "'"));
  }
  return get(key);
}

std::string MapReader::path(const char* key) const {
  return path_.empty() ? std::string(key) : path_ + "." + key;
}

bool MapReader::opt_number(const char* key, const Range& r, double& out) {
  return !has(key) || ctx_.number(get(key), path(key), r, out);
}
bool MapReader::req_number(const char* key, const Range& r, double& out) {
  const YAML::Node n = require(key);
  return n.IsDefined() && ctx_.number(n, path(key), r, out);
}
bool MapReader::opt_int(const char* key, std::int64_t lo, std::int64_t hi, std::int64_t& out) {
  return !has(key) || ctx_.integer(get(key), path(key), lo, hi, out);
}
bool MapReader::opt_int(const char* key, int lo, int hi, int& out) {
  std::int64_t v = out;
  if (!opt_int(key, std::int64_t{lo}, std::int64_t{hi}, v)) return false;
  out = static_cast<int>(v);
  return true;
}
bool MapReader::req_int(const char* key, int lo, int hi, int& out) {
  if (valid_ && !has(key)) {
    require(key);
    return false;
  }
  return opt_int(key, lo, hi, out);
}
bool MapReader::opt_bool(const char* key, bool& out) {
  return !has(key) || ctx_.boolean(get(key), path(key), out);
}
bool MapReader::opt_string(const char* key, std::string& out) {
  return !has(key) || ctx_.string(get(key), path(key), out);
}
bool MapReader::req_string(const char* key, std::string& out) {
  const YAML::Node n = require(key);
  return n.IsDefined() && ctx_.string(n, path(key), out);
}
bool MapReader::opt_choice(const char* key, std::initializer_list<const char*> choices, int& out) {
  return !has(key) || ctx_.choice(get(key), path(key), choices, out);
}
bool MapReader::req_choice(const char* key, std::initializer_list<const char*> choices, int& out) {
  const YAML::Node n = require(key);
  return n.IsDefined() && ctx_.choice(n, path(key), choices, out);
}

}  // namespace detail
}  // namespace aslpd::config
