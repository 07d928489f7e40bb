// The EDS parser (tools/eds) on small snippets written here: value forms, sub-objects,
// access types, section lines, and malformed files refused with their line.
#include <gtest/gtest.h>

#include <string>

#include "aslpd/eds/eds.hpp"

namespace aslpd::eds {
namespace {

const char* kSnippet =
    "[FileInfo]\n"                      // 1
    "FileName=drive.eds\n"              // 2
    "\n"                                // 3
    "[DeviceInfo]\n"                    // 4
    "VendorName=Acme Drives\n"          // 5
    "ProductName=AX-1 ; a comment\n"    // 6
    "NrOfRXPDO=4\n"                     // 7
    "NrOfTXPDO=0x4\n"                   // 8
    "\n"                                // 9
    "[MandatoryObjects]\n"              // 10
    "SupportedObjects=1\n"              // 11
    "1=0x1000\n"                        // 12
    "[OptionalObjects]\n"               // 13
    "SupportedObjects=2\n"              // 14
    "1=0x1800\n"                        // 15
    "2=0x6076\n"                        // 16
    "\n"                                // 17
    "[1000]\n"                          // 18
    "ParameterName=Device type\n"       // 19
    "ObjectType=0x7\n"                  // 20
    "DataType=0x0007\n"                 // 21
    "AccessType=ro\n"                   // 22
    "DefaultValue=0x00020192\n"         // 23
    "PDOMapping=0\n"                    // 24
    "\n"                                // 25
    "[1800]\n"                          // 26
    "ParameterName=TPDO1 communication\n"  // 27
    "ObjectType=0x9\n"                  // 28
    "SubNumber=2\n"                     // 29
    "\n"                                // 30
    "[1800sub0]\n"                      // 31
    "ParameterName=Highest sub-index\n" // 32
    "DataType=0x0005\n"                 // 33
    "AccessType=const\n"                // 34
    "DefaultValue=5\n"                  // 35
    "\n"                                // 36
    "[1800sub1]\n"                      // 37
    "ParameterName=COB-ID\n"            // 38
    "DataType=0x0007\n"                 // 39
    "AccessType=rw\n"                   // 40
    "DefaultValue=$NODEID+0x180\n"      // 41
    "\n"                                // 42
    "[6076]\n"                          // 43
    "ParameterName=Motor rated torque\n"  // 44
    "DefaultValue=200000\n"             // 45 (before DataType: either order)
    "DataType=0x0007\n"                 // 46
    "AccessType=RWR\n"                  // 47
    "PDOMapping=1\n";                   // 48

TEST(EdsParse, DeviceInfoListsAndObjects) {
  const ParseResult r = parse_text(kSnippet, "drive.eds", 3);
  ASSERT_TRUE(r.ok()) << r.error;
  const Eds& e = r.eds;
  EXPECT_EQ(e.device.vendor_name, "Acme Drives");
  EXPECT_EQ(e.device.product_name, "AX-1");  // inline comment stripped
  EXPECT_EQ(e.device.nr_rxpdo, 4);
  EXPECT_EQ(e.device.nr_txpdo, 4);
  EXPECT_EQ(e.listed.size(), 3u);
  EXPECT_TRUE(e.listed.count(0x6076));
  ASSERT_NE(e.find(0x1000), nullptr);
  EXPECT_EQ(e.find(0x1000)->default_value, 0x00020192);
  EXPECT_EQ(e.find(0x1000)->access, Access::kRo);
  EXPECT_EQ(e.find(0x1000)->line, 18);
  EXPECT_EQ(e.find(0x1000)->name, "Device type");
  EXPECT_EQ(e.find(0x1000, 1), nullptr);  // a VAR has sub 0 only
}

TEST(EdsParse, SubObjectsAndNodeId) {
  const ParseResult r = parse_text(kSnippet, "drive.eds", 3);
  ASSERT_TRUE(r.ok()) << r.error;
  const Eds& e = r.eds;
  ASSERT_TRUE(e.has(0x1800));
  EXPECT_EQ(e.objects.at(0x1800).main.object_type, 9);
  EXPECT_EQ(e.objects.at(0x1800).main.sub_number, 2);
  const Object* s0 = e.find(0x1800, 0);
  const Object* s1 = e.find(0x1800, 1);
  ASSERT_NE(s0, nullptr);
  ASSERT_NE(s1, nullptr);
  EXPECT_EQ(s0->access, Access::kConst);
  EXPECT_EQ(s0->section, "1800sub0");
  EXPECT_EQ(s1->default_value, 0x183);  // $NODEID+0x180, node 3
  EXPECT_EQ(s1->line, 37);
  EXPECT_EQ(e.where(*s1), "drive.eds:[1800sub1] (line 37)");
  EXPECT_EQ(e.find(0x1800, 2), nullptr);
}

TEST(EdsParse, AccessAndMappingAnyCase) {
  const ParseResult r = parse_text(kSnippet, "drive.eds");
  ASSERT_TRUE(r.ok()) << r.error;
  const Object* t = r.eds.find(0x6076);
  ASSERT_NE(t, nullptr);
  EXPECT_EQ(t->access, Access::kRwr);
  EXPECT_TRUE(t->pdo_mapping);
  EXPECT_TRUE(t->has_default);
  EXPECT_EQ(t->default_value, 200000);
  EXPECT_TRUE(writable(Access::kRww));
  EXPECT_FALSE(writable(Access::kConst));
  EXPECT_FALSE(writable(Access::kRo));
}

TEST(EdsParse, ValueForms) {
  std::int64_t v = 0;
  EXPECT_TRUE(parse_value("10000", 0, v));
  EXPECT_EQ(v, 10000);
  EXPECT_TRUE(parse_value("0x1A", 0, v));
  EXPECT_EQ(v, 26);
  EXPECT_TRUE(parse_value("010", 0, v));  // CiA 306: leading 0 is octal
  EXPECT_EQ(v, 8);
  EXPECT_TRUE(parse_value("-5", 0, v));
  EXPECT_EQ(v, -5);
  EXPECT_TRUE(parse_value("$NODEID+0x180", 5, v));
  EXPECT_EQ(v, 0x185);
  EXPECT_TRUE(parse_value("0x600+$NODEID", 5, v));
  EXPECT_EQ(v, 0x605);
  EXPECT_TRUE(parse_value("$nodeid", 7, v));
  EXPECT_EQ(v, 7);
  EXPECT_FALSE(parse_value("", 0, v));
  EXPECT_FALSE(parse_value("0x", 0, v));
  EXPECT_FALSE(parse_value("12ab", 0, v));
  EXPECT_FALSE(parse_value("$NODEID*2", 1, v));
  EXPECT_FALSE(parse_value("09", 0, v));  // not octal
}

TEST(EdsParse, StringDefaultsAreNotNumbers) {
  const ParseResult r = parse_text(
      "[1008]\nParameterName=Device name\nDataType=0x0009\nAccessType=const\n"
      "DefaultValue=AX-1 servo\n",
      "d.eds");
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_FALSE(r.eds.find(0x1008)->has_default);
}

TEST(EdsParse, MalformedLineRefusedWithItsLine) {
  const ParseResult r = parse_text("[DeviceInfo]\nVendorName=Acme\nthis is not ini\n", "bad.eds");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error.find("bad.eds:3:"), std::string::npos) << r.error;
}

TEST(EdsParse, BadAccessTypeRefusedWithItsLine) {
  const ParseResult r =
      parse_text("[6040]\nParameterName=Controlword\nAccessType=readwrite\n", "bad.eds");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error.find("bad.eds:3: AccessType=readwrite"), std::string::npos) << r.error;
}

TEST(EdsParse, BadDefaultRefusedWithItsLine) {
  const ParseResult r = parse_text(
      "[6076]\nDataType=0x0007\nDefaultValue=0xZZ\nAccessType=ro\n", "bad.eds");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error.find("bad.eds:3: DefaultValue=0xZZ"), std::string::npos) << r.error;
}

TEST(EdsParse, BadNumberInDeviceInfo) {
  const ParseResult r = parse_text("[DeviceInfo]\nNrOfRXPDO=four\n", "bad.eds");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error.find("bad.eds:2: NrOfRXPDO=four"), std::string::npos) << r.error;
}

TEST(EdsParse, MissingFile) {
  const ParseResult r = parse_file("/nonexistent/drive.eds");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error.find("cannot open"), std::string::npos);
}

}  // namespace
}  // namespace aslpd::eds
