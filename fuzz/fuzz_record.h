#pragma once
/// \file fuzz_record.h
/// Body of the record target (fuzz_record.cpp; replayed by tests/test_fuzz_replay.cpp).
// Reference records (record/record.h). Two paths per input:
//  1. parse_record as verify calls it: size, the bounded scan (syntax, depth, duplicate keys,
//     canonical text), format/version checks, key id, MAC;
//  2. the same JSON with a valid MAC put on it, so that the fuzzer also reaches the field-by-
//     field decoding (record_from_json) that only authenticated records get to. An accepted
//     record must survive serialize_record -> parse_record unchanged.
#include <algorithm>
#include <nlohmann/json.hpp>

#include "fuzz/fuzz_common.h"
#include "json/bounded_json.h"
#include "record/record.h"

namespace cagemark::fuzz {

/// The key the record seeds are written with (scripts/fuzz_corpus.py FUZZ_KEY).
inline const Bytes& fuzz_key() {
  static const std::string k = "cagemark-fuzz-key-0123456789abcdef";
  static const Bytes key(k.begin(), k.end());
  return key;
}

/// One input through both paths.
inline void fuzz_record(const std::uint8_t* data, std::size_t size) {
  init();
  const std::string text = as_string(data, size);
  const std::size_t depth = limits().max_json_depth;
  guarded([&] { (void)parse_record(text, fuzz_key(), depth); });

  // Path 2: sign what the fuzzer wrote (documents the bounded scan accepts: within the depth
  // limit, no duplicate keys). The scan's canonical text, which the MAC covers, must be exactly
  // nlohmann's dump of the parsed document.
  JsonScanOptions so;
  so.max_depth = depth;
  so.canonical = true;
  const JsonScan scan = scan_json(text, so);
  if (scan.refusal) return;
  nlohmann::json j = nlohmann::json::parse(text);
  require(scan.canonical == j.dump(), "the bounded scan's canonical text is the document's dump");
  if (!j.is_object()) return;
  guarded([&] {
    j.erase("mac");
    j["key_id"] = key_id(fuzz_key());
    const std::string mac = to_hex(hmac_sha256(fuzz_key(), "cagemark-record-mac-v1\n" + j.dump()));
    j["mac"] = {{"algorithm", "HMAC-SHA256"}, {"value", mac}};
    const Record r = parse_record(j.dump(), fuzz_key(), depth);
    const std::string again = serialize_record(r, fuzz_key());
    const Record r2 = parse_record(again, fuzz_key(), depth);
    require(record_to_json(r2) == record_to_json(r), "a record survives its own round trip");
  });
}

}  // namespace cagemark::fuzz
