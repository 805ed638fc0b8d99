#pragma once
/// \file convert.h
/// `cagemark convert`: an asset written in another format (by the output's extension).
#include <string>
#include <vector>

namespace cagemark {

struct ConvertReport {
  std::string input, output;
  std::string format;  ///< the output's format name ("obj", "glb", ...)
  std::size_t cages = 0;
  std::vector<std::string> files;  ///< every file written, output first
  /// The input had creases, corners or holes and the output format cannot store them.
  bool tags_dropped = false;
};

/// Reads `input` and writes it as `output` (atomically, every sibling file too). UsageError when
/// the output is the input or its extension is unknown; InputError on a bad input.
ConvertReport convert_file(const std::string& input, const std::string& output);

}  // namespace cagemark
