#pragma once
/// \file record_detail.h
/// Internal to src/record: the pieces of a record's document that reading (record.cpp) and the
/// third-party check (record_check.cpp) share.
#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>

#include "record/record.h"

namespace cagemark::record_detail {

/// The document without the members its MAC and digest do not cover (mac, signature, timestamp).
nlohmann::json body_of(nlohmann::json j);
/// SHA-256 of the body's canonical text, hex.
std::string digest_hex(const nlohmann::json& body);
/// What an Ed25519 signature of a record signs.
std::string signed_message(const std::string& digest);
/// A record's document without its MAC checked, after the same bounded scan.
nlohmann::json parse_document(const std::string& text, std::size_t max_depth);
/// The Record of a parsed document, with its signature and token.
Record record_of(const nlohmann::json& j);
/// The time of an RFC 3161 token, or "" when it cannot be parsed.
std::string timestamp_json_time(const std::string& token_der);

}  // namespace cagemark::record_detail
