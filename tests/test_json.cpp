// The bounded JSON scan (json/bounded_json.h): its canonical text is nlohmann's compact dump
// of the parsed document for any accepted text (random documents with keys in any order,
// escapes, control characters, UTF-8, every number form), the root member it skips is left out
// exactly, and it refuses depth, value count and duplicate keys wherever they occur — also in
// documents far larger than the ones the quadratic callback parser could handle.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "core/prf.h"
#include "json/bounded_json.h"

using namespace cagemark;
using nlohmann::json;

namespace {

/// Random JSON text: objects with keys in random (not sorted) order, arrays, strings with
/// escapes and multi-byte characters, integers, negatives, floats in every notation.
class RandomJson {
 public:
  explicit RandomJson(std::uint64_t seed) : rng_(seed) {}
  std::string document() { return object(0); }

 private:
  std::size_t below(std::size_t n) { return static_cast<std::size_t>(rng_.next_u64() % n); }
  std::string value(int depth) {
    switch (below(depth > 5 ? 6 : 8)) {
      case 0:
        return "null";
      case 1:
        return below(2) ? "true" : "false";
      case 2:
        return number();
      case 3:
        return number();
      case 4:
      case 5:
        return string();
      case 6:
        return object(depth + 1);
      default:
        return array(depth + 1);
    }
  }
  std::string number() {
    static const char* forms[] = {"0",
                                  "-0",
                                  "7",
                                  "-12",
                                  "18446744073709551615",
                                  "-9223372036854775808",
                                  "1.0",
                                  "-0.0",
                                  "0.1",
                                  "1e14",
                                  "1E15",
                                  "1e16",
                                  "2.5e-7",
                                  "1e-5",
                                  "123456.789",
                                  "3.141592653589793",
                                  "1e308",
                                  "4.9e-324",
                                  "100",
                                  "9007199254740993",
                                  "1.5E+3",
                                  "-2e0"};
    return forms[below(sizeof forms / sizeof *forms)];
  }
  std::string string() {
    static const char* parts[] = {
        "a",       "key",     "\\\"",     "\\\\",           "\\n",          "\\t", "\\u0001",
        "\\u001f", "\\u00e9", "\xc3\xa9", "\\ud83d\\ude00", "\xe2\x82\xac", "/",   "\\/",
        "~",       "\x7f",    " ",        "\\b\\f\\r"};
    std::string s = "\"";
    for (std::size_t i = below(5); i > 0; --i) s += parts[below(sizeof parts / sizeof *parts)];
    return s + "\"";
  }
  std::string object(int depth) {
    std::string s = "{";
    const std::size_t n = below(6);
    const bool ascending = below(2) == 0;
    for (std::size_t i = 0; i < n; ++i) {
      // Unique keys (a distinct digit first), ascending or descending: both paths of the scan.
      const std::size_t d = ascending ? i : n - i;
      s += (i ? "," : "") + std::string(" ") + string().insert(1, std::to_string(d) + "k") + " : " +
           value(depth);
    }
    return s + "}";
  }
  std::string array(int depth) {
    std::string s = "[";
    for (std::size_t i = below(5); i > 0; --i) s += value(depth) + (i > 1 ? ",\n" : "");
    return s + "]";
  }
  DetRng rng_;
};

JsonScan scan(const std::string& text, JsonScanOptions o = {}) { return scan_json(text, o); }

JsonScanOptions canonical(const std::string& skip = "") {
  JsonScanOptions o;
  o.canonical = true;
  if (!skip.empty()) o.canonical_skip_root_keys = {skip};
  return o;
}

}  // namespace

TEST(BoundedJson, CanonicalTextIsNlohmannsCompactDump) {
  std::size_t nested = 0, reordered = 0;
  for (std::uint64_t seed = 1; seed <= 400; ++seed) {
    const std::string text = RandomJson(seed).document();
    const JsonScan s = scan(text, canonical());
    ASSERT_FALSE(s.refusal) << seed << ": " << s.refusal->detail << "\n" << text;
    EXPECT_EQ(s.canonical, json::parse(text).dump()) << "seed " << seed << "\n" << text;
    EXPECT_TRUE(s.root_is_object);
    nested += s.depth >= 3;
    reordered += nlohmann::ordered_json::parse(text).dump() != s.canonical;
  }
  // The documents exercise nesting and the reordering of keys.
  EXPECT_GT(nested, 40u);
  EXPECT_GT(reordered, 100u);
}

TEST(BoundedJson, SkippedRootMemberIsLeftOutExactly) {
  for (std::uint64_t seed = 1; seed <= 200; ++seed) {
    std::string text = RandomJson(seed).document();
    // A "mac" member at the front, the middle or the end of the root object.
    const std::string mac = "\"mac\": {\"value\": \"ab\", \"x\": [1, {\"mac\": 2}]}";
    const std::size_t where = seed % 3;
    if (json::parse(text).empty()) {
      text = "{" + mac + "}";
    } else if (where == 0) {
      text = "{" + mac + "," + text.substr(1);
    } else if (where == 1) {
      text.insert(text.rfind('}'), "," + mac);
    } else {  // after the first member
      std::string t = "{";
      bool first = true;
      const json members = json::parse(text);
      for (const auto& [k, v] : members.items()) {
        t += (first ? "" : ",") + json(k).dump() + ":" + v.dump();
        if (first) t += "," + mac;
        first = false;
      }
      text = t + "}";
    }
    json j = json::parse(text);
    j.erase("mac");
    const JsonScan s = scan(text, canonical("mac"));
    ASSERT_FALSE(s.refusal) << text;
    EXPECT_EQ(s.canonical, j.dump()) << text;
  }
}

TEST(BoundedJson, CapturesScalarsAtObjectPaths) {
  JsonScanOptions o;
  o.capture = {{"format"}, {"mac", "value"}, {"v"}};
  const JsonScan s =
      scan(R"({"v": [1], "mac": {"value": "abc"}, "format": "f", "x": {"format": 1}})", o);
  ASSERT_FALSE(s.refusal);
  EXPECT_EQ(s.captured.at("format"), "f");
  EXPECT_EQ(s.captured.at("mac/value"), "abc");
  EXPECT_FALSE(s.captured.count("v"));  // not a scalar
  EXPECT_EQ(s.captured.size(), 2u);
}

TEST(BoundedJson, DepthIsRefusedPastTheLimit) {
  auto nested = [](std::size_t n) { return std::string(n, '[') + std::string(n, ']'); };
  EXPECT_FALSE(scan(nested(64)).refusal);
  const JsonScan s = scan(nested(65));
  ASSERT_TRUE(s.refusal);
  EXPECT_EQ(s.refusal->kind, JsonRefusal::Kind::Depth);
  EXPECT_EQ(s.refusal->count, 65u);
  // A million levels: refused at level 65, never recursed into.
  const JsonScan deep = scan(nested(1'000'000));
  ASSERT_TRUE(deep.refusal);
  EXPECT_EQ(deep.refusal->kind, JsonRefusal::Kind::Depth);
  EXPECT_EQ(deep.depth, 64u);
}

TEST(BoundedJson, DuplicateKeysAreRefusedInAndOutOfOrder) {
  struct Case {
    const char* text;
    const char* key;
    const char* where;
  };
  for (const Case& c :
       {Case{R"({"a": 1, "a": 2})", "a", ""}, Case{R"({"b": 1, "a": 2, "b": 3})", "b", ""},
        Case{R"({"x": [0, {"k": 1, "j": 2, "k": 1}]})", "k", "/x/1"},
        Case{R"({"o": {"p/q": {"z": 1, "z": 1}}})", "z", "/o/p~1q"}}) {
    for (bool canon : {false, true}) {
      JsonScanOptions o;
      o.canonical = canon;
      const JsonScan s = scan(c.text, o);
      ASSERT_TRUE(s.refusal) << c.text;
      EXPECT_EQ(s.refusal->kind, JsonRefusal::Kind::DuplicateKey) << c.text;
      EXPECT_EQ(s.refusal->detail, c.key) << c.text;
      EXPECT_EQ(s.refusal->where, c.where) << c.text;
      EXPECT_TRUE(s.canonical.empty());
    }
  }
  JsonScanOptions allow;
  allow.refuse_duplicate_keys = false;
  EXPECT_FALSE(scan(R"({"a": 1, "a": 2})", allow).refusal);
  // The same key in different objects is no duplicate.
  EXPECT_FALSE(scan(R"({"a": {"a": 1}, "b": {"a": 2}})").refusal);
}

TEST(BoundedJson, ValueCountAndCanonicalSizeAreBounded) {
  JsonScanOptions o;
  o.max_values = 5;
  EXPECT_FALSE(scan("[1, 2, 3, 4]", o).refusal);  // 5 values with the array
  const JsonScan s = scan("[1, 2, 3, 4, 5]", o);
  ASSERT_TRUE(s.refusal);
  EXPECT_EQ(s.refusal->kind, JsonRefusal::Kind::Values);
  EXPECT_EQ(s.refusal->count, 6u);
  // Numbers that grow when written canonically: "1e14" is "100000000000000.0".
  JsonScanOptions c = canonical();
  const std::string grows = "[" + std::string("1e14,") + "1e14]";
  c.max_canonical_bytes = grows.size();
  const JsonScan g = scan(grows, c);
  ASSERT_TRUE(g.refusal);
  EXPECT_EQ(g.refusal->kind, JsonRefusal::Kind::Canonical);
}

TEST(BoundedJson, SyntaxErrorsAreRefusalsNotExceptions) {
  for (const char* bad :
       {"", "{", "{\"a\" 1}", "[1,]", "{\"a\": 1e999}", "\"\xff\"", "[1] x", "nul"}) {
    const JsonScan s = scan(bad, canonical());
    ASSERT_TRUE(s.refusal) << bad;
    EXPECT_EQ(s.refusal->kind, JsonRefusal::Kind::Syntax) << bad;
    EXPECT_FALSE(s.refusal->detail.empty());
  }
}

TEST(BoundedJson, ManySiblingObjectsScanInOnePass) {
  // The shape that makes a callback parser quadratic (400,000 empty objects in one array);
  // here one pass. Behaviour only: timings are in results/hardening/.
  std::string text = "{\"extras\":[";
  for (int i = 0; i < 400'000; ++i) text += i ? ",{}" : "{}";
  text += "]}";
  const JsonScan s = scan(text, canonical());
  ASSERT_FALSE(s.refusal);
  EXPECT_EQ(s.values, 400'002u);
  EXPECT_EQ(s.canonical.size(), text.size());
  EXPECT_TRUE(s.canonical == text);  // already compact and canonical (not printed: 1.2 MB)
}
