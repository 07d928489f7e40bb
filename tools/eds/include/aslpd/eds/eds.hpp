// A drive's EDS (CiA 306 electronic data sheet, INI format) as far as the configuration
// checks need it: [DeviceInfo], the object lists and each object's section. Parsed once at
// configuration time (std containers, no exceptions escape): the result or an error string
// "file:line: what". The master does not use it at bring-up; it probes the drive itself.
#pragma once

#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <vector>

namespace aslpd::eds {

// CiA 306 AccessType. rww / rwr: read-write, mappable into an RPDO / a TPDO respectively.
enum class Access : std::uint8_t { kRo, kWo, kRw, kRww, kRwr, kConst };
const char* to_string(Access a);
bool writable(Access a);  // wo, rw, rww, rwr: an SDO download is allowed

// One [XXXX] or [XXXXsubN] section.
struct Object {
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  std::string section;  // as written, e.g. "6076" or "608Fsub1"
  int line = 0;         // of the section header, 1-based
  std::string name;     // ParameterName
  int object_type = 7;  // 7 VAR (the CiA 306 default), 8 ARRAY, 9 RECORD
  std::uint16_t data_type = 0;
  Access access = Access::kRo;
  bool pdo_mapping = false;
  bool has_default = false;        // DefaultValue given and not empty
  std::int64_t default_value = 0;  // evaluated, $NODEID replaced by the node id given
  int sub_number = 0;              // SubNumber of an ARRAY / RECORD
};

// An object: its main section and, for ARRAY / RECORD, the sub sections.
struct Entry {
  Object main;
  std::map<std::uint8_t, Object> subs;
};

struct DeviceInfo {
  std::string vendor_name;
  std::string product_name;
  int nr_rxpdo = -1;  // -1: not given
  int nr_txpdo = -1;
  int line = 0;
};

struct Eds {
  std::string file;
  DeviceInfo device;
  std::map<std::uint16_t, Entry> objects;
  std::set<std::uint16_t> listed;  // in [Mandatory|Optional|Manufacturer]Objects

  bool has(std::uint16_t index) const { return objects.count(index) != 0; }
  // The record of index:sub; a VAR's own section is its sub 0. nullptr when absent.
  const Object* find(std::uint16_t index, std::uint8_t sub = 0) const;
  // "drive.eds:[6076] (line 212)": where a message about o points.
  std::string where(const Object& o) const;
};

struct ParseResult {
  Eds eds;
  std::string error;  // empty: parsed; else "file:line: what"
  bool ok() const { return error.empty(); }
};

// node_id replaces $NODEID in DefaultValue (0: not known, $NODEID counts as 0).
ParseResult parse_file(const std::string& path, int node_id = 0);
// From text (tests); `name` stands in for the file name in messages.
ParseResult parse_text(const std::string& text, const std::string& name, int node_id = 0);

// A CiA 306 integer: decimal, 0x hex, leading-0 octal, optionally "$NODEID+" or "+$NODEID"
// around it. false when malformed.
bool parse_value(const std::string& text, int node_id, std::int64_t& out);

}  // namespace aslpd::eds
