#pragma once
/// \file text.h
/// Text helpers shared by the HTML and SVG writers.
#include <cstddef>
#include <string>
#include <vector>

namespace cagemark {

/// `s` with <, >, & and " replaced by their entities: safe as XML/HTML text and attribute value.
std::string xml_escape(const std::string& s);

/// The first `limit` items joined by "; ", then "; and N more" when there are more: messages
/// that name what they refuse stay short however many items there are.
std::string list_some(const std::vector<std::string>& items, std::size_t limit = 5);

}  // namespace cagemark
