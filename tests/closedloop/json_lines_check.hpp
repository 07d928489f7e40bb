// A small JSON reader for the tests of `--json` (written apart from the emitter in
// tools/aslpd/json_lines.hpp, sharing nothing with it): one line = one value, strict
// grammar (RFC 8259: no NaN, no trailing commas, no comments, nothing after the value),
// numbers read with strtod after their syntax is checked. Plus the comparison of the
// iteration lines with iterations.csv of the same run.
#pragma once

#include <gtest/gtest.h>

#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace aslpd::testing_support {

struct Json {
  enum class Kind { kNull, kBool, kNumber, kString, kArray, kObject } kind = Kind::kNull;
  bool b = false;
  double num = 0.0;
  std::string str;
  std::vector<Json> arr;
  std::map<std::string, Json> obj;
  const Json* get(const std::string& key) const {
    const auto it = obj.find(key);
    return it == obj.end() ? nullptr : &it->second;
  }
  // The member, or (a test failure and) null when it is missing.
  const Json& at(const std::string& key) const {
    static const Json missing{};
    const Json* v = get(key);
    if (v == nullptr) ADD_FAILURE() << "no key '" << key << "'";
    return v != nullptr ? *v : missing;
  }
};

class JsonReader {
 public:
  // False with a message naming the column on any deviation from the grammar.
  static bool parse(const std::string& text, Json& out, std::string& err) {
    JsonReader r(text);
    if (!r.value(out, 0)) {
      err = r.err_;
      return false;
    }
    r.ws();
    if (r.i_ != text.size()) {
      err = "trailing characters at column " + std::to_string(r.i_ + 1);
      return false;
    }
    return true;
  }

 private:
  explicit JsonReader(const std::string& t) : t_(t) {}
  bool fail(const std::string& what) {
    err_ = what + " at column " + std::to_string(i_ + 1);
    return false;
  }
  void ws() {
    while (i_ < t_.size() && (t_[i_] == ' ' || t_[i_] == '\t' || t_[i_] == '\r' || t_[i_] == '\n'))
      ++i_;
  }
  bool lit(const char* word) {
    const std::string w(word);
    if (t_.compare(i_, w.size(), w) != 0) return false;
    i_ += w.size();
    return true;
  }
  bool digits() {
    const std::size_t s = i_;
    while (i_ < t_.size() && std::isdigit(static_cast<unsigned char>(t_[i_]))) ++i_;
    return i_ > s;
  }
  bool number(Json& out) {
    const std::size_t s = i_;
    if (t_[i_] == '-') ++i_;
    if (i_ < t_.size() && t_[i_] == '0') {
      ++i_;
    } else if (!digits()) {
      return fail("bad number");
    }
    if (i_ < t_.size() && t_[i_] == '.') {
      ++i_;
      if (!digits()) return fail("no digits after '.'");
    }
    if (i_ < t_.size() && (t_[i_] == 'e' || t_[i_] == 'E')) {
      ++i_;
      if (i_ < t_.size() && (t_[i_] == '+' || t_[i_] == '-')) ++i_;
      if (!digits()) return fail("no exponent digits");
    }
    out.kind = Json::Kind::kNumber;
    out.num = std::strtod(t_.substr(s, i_ - s).c_str(), nullptr);
    return true;
  }
  bool string(std::string& out) {
    ++i_;  // opening quote
    while (i_ < t_.size() && t_[i_] != '"') {
      const char c = t_[i_++];
      if (static_cast<unsigned char>(c) < 0x20) return fail("control character in a string");
      if (c != '\\') {
        out += c;
        continue;
      }
      if (i_ >= t_.size()) return fail("unfinished escape");
      const char e = t_[i_++];
      switch (e) {
        case '"':
          out += '"';
          break;
        case '\\':
          out += '\\';
          break;
        case '/':
          out += '/';
          break;
        case 'n':
          out += '\n';
          break;
        case 't':
          out += '\t';
          break;
        case 'r':
          out += '\r';
          break;
        case 'b':
          out += '\b';
          break;
        case 'f':
          out += '\f';
          break;
        case 'u':
          if (i_ + 4 > t_.size()) return fail("short \\u escape");
          out += static_cast<char>(std::strtol(t_.substr(i_, 4).c_str(), nullptr, 16));
          i_ += 4;
          break;
        default:
          return fail("unknown escape");
      }
    }
    if (i_ >= t_.size()) return fail("unterminated string");
    ++i_;
    return true;
  }
  bool value(Json& out, int depth) {
    if (depth > 16) return fail("nested too deep");
    ws();
    if (i_ >= t_.size()) return fail("value expected");
    const char c = t_[i_];
    if (c == '{') {
      ++i_;
      out.kind = Json::Kind::kObject;
      ws();
      if (i_ < t_.size() && t_[i_] == '}') return ++i_, true;
      for (;;) {
        ws();
        if (i_ >= t_.size() || t_[i_] != '"') return fail("key expected");
        std::string key;
        if (!string(key)) return false;
        if (out.obj.count(key) != 0) return fail("duplicate key '" + key + "'");
        ws();
        if (i_ >= t_.size() || t_[i_] != ':') return fail("':' expected");
        ++i_;
        if (!value(out.obj[key], depth + 1)) return false;
        ws();
        if (i_ < t_.size() && t_[i_] == ',') {
          ++i_;
          continue;
        }
        if (i_ < t_.size() && t_[i_] == '}') return ++i_, true;
        return fail("',' or '}' expected");
      }
    }
    if (c == '[') {
      ++i_;
      out.kind = Json::Kind::kArray;
      ws();
      if (i_ < t_.size() && t_[i_] == ']') return ++i_, true;
      for (;;) {
        out.arr.emplace_back();
        if (!value(out.arr.back(), depth + 1)) return false;
        ws();
        if (i_ < t_.size() && t_[i_] == ',') {
          ++i_;
          continue;
        }
        if (i_ < t_.size() && t_[i_] == ']') return ++i_, true;
        return fail("',' or ']' expected");
      }
    }
    if (c == '"') {
      out.kind = Json::Kind::kString;
      return string(out.str);
    }
    if (c == '-' || std::isdigit(static_cast<unsigned char>(c))) return number(out);
    if (lit("true")) return out.kind = Json::Kind::kBool, out.b = true, true;
    if (lit("false")) return out.kind = Json::Kind::kBool, out.b = false, true;
    if (lit("null")) return out.kind = Json::Kind::kNull, true;
    return fail("unexpected character");
  }

  const std::string& t_;
  std::size_t i_ = 0;
  std::string err_;
};

// Every stdout line must be one JSON object.
inline std::vector<Json> json_lines(const std::string& stdout_text) {
  std::vector<Json> out;
  std::istringstream in(stdout_text);
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    Json v;
    std::string err;
    EXPECT_TRUE(JsonReader::parse(line, v, err))
        << "stdout line " << n << ": " << err << ": " << line;
    EXPECT_EQ(v.kind, Json::Kind::kObject) << "stdout line " << n << ": " << line;
    out.push_back(std::move(v));
  }
  return out;
}

inline std::string g9(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

// The iteration objects against iterations.csv (%.9g) of the same run: each JSON number,
// printed again with %.9g, must be the CSV's text exactly. That holds only if the JSON
// carried the double itself (a number with fewer digits would round differently).
inline void expect_iterations_match_csv(const std::vector<Json>& lines, const std::string& csv,
                                        int joints) {
  std::istringstream in(csv);
  std::string row;
  ASSERT_TRUE(std::getline(in, row));  // header
  int checked = 0;
  for (const Json& o : lines) {
    if (o.at("type").str != "iteration") continue;
    const Json& it = o.at("iteration");
    const Json& e = o.at("max_abs_e_rad");
    const Json& ed = o.at("max_abs_edot_rad_s");
    const Json& rms = o.at("rms_e_rad");
    const Json& wall = o.at("wall_s");
    ASSERT_EQ(wall.kind, Json::Kind::kNumber);
    EXPECT_GE(wall.num, 0.0);
    ASSERT_EQ(e.arr.size(), static_cast<std::size_t>(joints));
    ASSERT_EQ(ed.arr.size(), static_cast<std::size_t>(joints));
    ASSERT_EQ(rms.arr.size(), static_cast<std::size_t>(joints));
    for (int i = 0; i < joints; ++i) {
      ASSERT_TRUE(std::getline(in, row)) << "iterations.csv ends before iteration " << it.num;
      const auto u = static_cast<std::size_t>(i);
      const std::string want = std::to_string(static_cast<int>(it.num)) + "," +
                               std::to_string(i + 1) + "," + g9(e.arr[u].num) + "," +
                               g9(ed.arr[u].num) + "," + g9(rms.arr[u].num);
      EXPECT_EQ(row, want);
      ++checked;
    }
  }
  EXPECT_FALSE(std::getline(in, row)) << "iterations.csv has a row the JSON lines lack: " << row;
  EXPECT_GT(checked, 0);
}

}  // namespace aslpd::testing_support
