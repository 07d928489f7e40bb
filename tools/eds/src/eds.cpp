// EDS parsing with inih: ini_parse_stream() runs our handler for every key=value; our reader
// hands inih one line at a time, so it knows the line number of every key and section header
// (inih's handler gets none in Debian's build: INI_HANDLER_LINENO is 0).
#include "aslpd/eds/eds.hpp"

#include <ini.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <utility>

namespace aslpd::eds {

const char* to_string(Access a) {
  switch (a) {
    case Access::kRo:
      return "ro";
    case Access::kWo:
      return "wo";
    case Access::kRw:
      return "rw";
    case Access::kRww:
      return "rww";
    case Access::kRwr:
      return "rwr";
    case Access::kConst:
      return "const";
  }
  return "?";
}

bool writable(Access a) {
  return a != Access::kRo && a != Access::kConst;
}

const Object* Eds::find(std::uint16_t index, std::uint8_t sub) const {
  const auto it = objects.find(index);
  if (it == objects.end()) return nullptr;
  const Entry& e = it->second;
  if (e.subs.empty()) return sub == 0 ? &e.main : nullptr;
  const auto s = e.subs.find(sub);
  return s == e.subs.end() ? nullptr : &s->second;
}

std::string Eds::where(const Object& o) const {
  return file + ":[" + o.section + "] (line " + std::to_string(o.line) + ")";
}

namespace {

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool parse_unsigned(const std::string& t, std::int64_t& out) {
  int base = 10;
  std::size_t at = 0;
  if (t.size() > 2 && t[0] == '0' && (t[1] == 'x' || t[1] == 'X')) {
    base = 16;
    at = 2;
  } else if (t.size() > 1 && t[0] == '0') {
    base = 8;  // CiA 306: a leading 0 is octal
    at = 1;
  }
  if (at >= t.size()) return false;
  const char* end = t.data() + t.size();
  const auto [p, ec] = std::from_chars(t.data() + at, end, out, base);
  return ec == std::errc{} && p == end;
}

// Data types whose DefaultValue is not an integer: REAL32, strings, DOMAIN, REAL64.
bool numeric_type(std::uint16_t dt) {
  return dt != 0x0008 && dt != 0x0009 && dt != 0x000A && dt != 0x000B && dt != 0x000F &&
         dt != 0x0011;
}

struct Parser {
  Parser(Eds& e, int node) : eds(e), node_id(node) {}
  Eds& eds;
  int node_id;
  const char* text = nullptr;  // the file's bytes, read line by line by reader()
  std::size_t pos = 0;
  std::size_t size = 0;
  int line = 0;  // of the line inih is working on
  std::map<std::string, int> section_lines;
  std::string error;
  int error_line = 0;
  // DefaultValue is evaluated once DataType is known (either order is legal).
  struct PendingDefault {
    std::uint16_t index;
    int sub;  // -1: the main section
    std::string text;
    int line;
  };
  std::vector<PendingDefault> defaults;

  bool fail(const std::string& what) {
    if (error.empty()) {
      error = eds.file + ":" + std::to_string(line) + ": " + what;
      error_line = line;
    }
    return false;
  }

  // Object section names: "6076" (main) or "608Fsub1" (sub, hex). false: not an object's.
  static bool object_section(const std::string& s, std::uint16_t& index, int& sub) {
    if (s.size() < 4) return false;
    for (int k = 0; k < 4; ++k) {
      if (!std::isxdigit(static_cast<unsigned char>(s[static_cast<std::size_t>(k)]))) return false;
    }
    unsigned v = 0;
    std::from_chars(s.data(), s.data() + 4, v, 16);
    index = static_cast<std::uint16_t>(v);
    if (s.size() == 4) {
      sub = -1;
      return true;
    }
    const std::string rest = lower(s.substr(4));
    if (rest.size() < 4 || rest.compare(0, 3, "sub") != 0) return false;
    unsigned sv = 0;
    const auto [p, ec] = std::from_chars(rest.data() + 3, rest.data() + rest.size(), sv, 16);
    if (ec != std::errc{} || p != rest.data() + rest.size() || sv > 0xFF) return false;
    sub = static_cast<int>(sv);
    return true;
  }

  Object& object(std::uint16_t index, int sub, const std::string& section) {
    Entry& e = eds.objects[index];
    Object& o = sub < 0 ? e.main : e.subs[static_cast<std::uint8_t>(sub)];
    if (o.section.empty()) {
      o.index = index;
      o.sub = static_cast<std::uint8_t>(sub < 0 ? 0 : sub);
      o.section = section;
      o.line = section_lines.count(section) != 0 ? section_lines[section] : line;
    }
    return o;
  }

  bool integer(const std::string& key, const std::string& v, std::int64_t lo, std::int64_t hi,
               std::int64_t& out) {
    if (!parse_value(v, node_id, out) || out < lo || out > hi) {
      return fail(key + "=" + v + ": expected an integer in " + std::to_string(lo) + ".." +
                  std::to_string(hi));
    }
    return true;
  }

  bool on_key(const std::string& section, const std::string& key_in, const std::string& v) {
    const std::string s = lower(section);
    const std::string key = lower(key_in);
    std::int64_t n = 0;
    if (s == "deviceinfo") {
      eds.device.line = section_lines.count(section) != 0 ? section_lines[section] : line;
      if (key == "vendorname") eds.device.vendor_name = v;
      if (key == "productname") eds.device.product_name = v;
      if (key == "nrofrxpdo" || key == "nroftxpdo") {
        if (!integer(key_in, v, 0, 512, n)) return false;
        (key == "nrofrxpdo" ? eds.device.nr_rxpdo : eds.device.nr_txpdo) = static_cast<int>(n);
      }
      return true;
    }
    if (s == "mandatoryobjects" || s == "optionalobjects" || s == "manufacturerobjects") {
      if (key == "supportedobjects") return integer(key_in, v, 0, 65535, n);
      if (!integer(key_in, v, 0x0001, 0xFFFF, n)) return false;  // "1=0x1000"
      eds.listed.insert(static_cast<std::uint16_t>(n));
      return true;
    }
    std::uint16_t index = 0;
    int sub = 0;
    if (!object_section(section, index, sub)) return true;  // [FileInfo], [Comments], ...
    Object& o = object(index, sub, section);
    if (key == "parametername") {
      o.name = v;
    } else if (key == "objecttype") {
      if (!integer(key_in, v, 0, 9, n)) return false;
      o.object_type = static_cast<int>(n);
    } else if (key == "datatype") {
      if (!integer(key_in, v, 0, 0xFFFF, n)) return false;
      o.data_type = static_cast<std::uint16_t>(n);
    } else if (key == "accesstype") {
      static const std::pair<const char*, Access> kAccess[] = {
          {"ro", Access::kRo},   {"wo", Access::kWo},   {"rw", Access::kRw},
          {"rww", Access::kRww}, {"rwr", Access::kRwr}, {"const", Access::kConst}};
      const std::string a = lower(v);
      const auto it = std::find_if(std::begin(kAccess), std::end(kAccess),
                                   [&](const auto& p) { return a == p.first; });
      if (it == std::end(kAccess)) {
        return fail(key_in + "=" + v + ": expected ro, wo, rw, rww, rwr or const");
      }
      o.access = it->second;
    } else if (key == "pdomapping") {
      if (v != "0" && v != "1") return fail(key_in + "=" + v + ": expected 0 or 1");
      o.pdo_mapping = v == "1";
    } else if (key == "subnumber") {
      if (!integer(key_in, v, 0, 256, n)) return false;
      o.sub_number = static_cast<int>(n);
    } else if (key == "defaultvalue") {
      if (!v.empty()) defaults.push_back({index, sub, v, line});
    }
    return true;
  }

  void finish_defaults() {
    for (const PendingDefault& d : defaults) {
      Entry& e = eds.objects[d.index];
      Object& o = d.sub < 0 ? e.main : e.subs[static_cast<std::uint8_t>(d.sub)];
      if (!numeric_type(o.data_type)) continue;
      if (!parse_value(d.text, node_id, o.default_value)) {
        line = d.line;
        fail("DefaultValue=" + d.text +
             ": expected an integer (decimal, 0x hex, leading-0 octal, $NODEID+...)");
        return;
      }
      o.has_default = true;
    }
  }

  static char* reader(char* str, int num, void* stream) {
    auto* p = static_cast<Parser*>(stream);
    if (p->pos >= p->size) return nullptr;
    const char* begin = p->text + p->pos;
    const void* nl = std::memchr(begin, '\n', p->size - p->pos);
    const std::size_t len = nl != nullptr
                                ? static_cast<std::size_t>(static_cast<const char*>(nl) - begin) + 1
                                : p->size - p->pos;
    p->pos += len;
    ++p->line;
    // A line longer than inih's buffer is cut (EDS lines are short; the rest is not parsed).
    const std::size_t n = std::min(len, static_cast<std::size_t>(num - 1));
    std::memcpy(str, begin, n);
    str[n] = '\0';
    // Section headers: their line, for messages naming the section.
    std::size_t a = 0;
    while (a < n && std::isspace(static_cast<unsigned char>(str[a]))) ++a;
    if (a < n && str[a] == '[') {
      const char* close = std::strchr(str + a, ']');
      if (close != nullptr) {
        const std::string name(str + a + 1, static_cast<std::size_t>(close - (str + a + 1)));
        p->section_lines.emplace(name, p->line);
      }
    }
    return str;
  }

  static int handler(void* user, const char* section, const char* name, const char* value) {
    auto* p = static_cast<Parser*>(user);
    return p->on_key(section, name, value) ? 1 : 0;
  }
};

}  // namespace

bool parse_value(const std::string& text, int node_id, std::int64_t& out) {
  std::string t;
  for (char c : text) {
    if (!std::isspace(static_cast<unsigned char>(c))) t += c;
  }
  std::int64_t add = 0;
  const std::string l = lower(t);
  if (const std::size_t at = l.find("$nodeid"); at != std::string::npos) {
    // "$NODEID+0x180" or "0x180+$NODEID": remove the token and its '+'.
    std::string rest = t.substr(0, at) + t.substr(at + 7);
    if (!rest.empty() && rest.front() == '+')
      rest.erase(0, 1);
    else if (!rest.empty() && rest.back() == '+')
      rest.pop_back();
    else if (!rest.empty())
      return false;
    add = node_id;
    if (rest.empty()) {
      out = add;
      return true;
    }
    t = rest;
  }
  bool negative = false;
  if (!t.empty() && t[0] == '-') {
    negative = true;
    t.erase(0, 1);
  }
  std::int64_t v = 0;
  if (!parse_unsigned(t, v)) return false;
  out = (negative ? -v : v) + add;
  return true;
}

ParseResult parse_text(const std::string& text, const std::string& name, int node_id) {
  ParseResult r;
  r.eds.file = name;
  Parser p(r.eds, node_id);
  p.text = text.data();
  p.size = text.size();
  const int first_bad = ini_parse_stream(&Parser::reader, &p, &Parser::handler, &p);
  if (first_bad > 0 && (p.error.empty() || first_bad < p.error_line)) {
    // inih's own refusal: a line that is neither [section], key=value nor a comment.
    r.error = name + ":" + std::to_string(first_bad) +
              ": not an EDS line (expected [section], Key=Value or a ; comment)";
    return r;
  }
  if (first_bad < 0) {
    r.error = name + ": inih could not allocate its line buffer";
    return r;
  }
  if (p.error.empty()) p.finish_defaults();
  r.error = p.error;
  return r;
}

ParseResult parse_file(const std::string& path, int node_id) {
  std::error_code ec;
  std::ifstream in(path, std::ios::binary);
  // A directory opens as a stream on Linux (and reads as nothing): refused as well.
  if (!in || !std::filesystem::is_regular_file(path, ec)) {
    ParseResult r;
    r.eds.file = path;
    r.error = path + ": cannot open the file";
    return r;
  }
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_text(ss.str(), path, node_id);
}

}  // namespace aslpd::eds
