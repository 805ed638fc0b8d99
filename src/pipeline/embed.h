#pragma once
/// \file embed.h
/// `cagemark embed`: read an asset, mark its cage, self-check, write the asset and its record.
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "core/bits.h"
#include "core/prf.h"
#include "spectral/basis.h"
#include "spectral/digest.h"
#include "watermark/options.h"

namespace cagemark {

struct EmbedOptions {
  std::string input;
  std::string output;
  std::string record;                 ///< empty: `<output>.cagemark.json`
  Bits message;                       ///< k = watermark.bits bits
  Bytes key;
  WatermarkOptions watermark;
  SpectralOptions spectral;
  std::optional<Scheme> scheme;       ///< override the file's (or the automatic) scheme
  bool distortion = true;             ///< measure the limit-surface distortion (paper Table 2)
  int distortion_level = 3;           ///< subdivision level of the distortion sampling
  bool self_check = true;             ///< re-read the written bytes and verify them
};

struct EmbedReport {
  std::string output, record;
  nlohmann::json cages = nlohmann::json::array();  ///< per cage: counts, plan, distortion
  std::map<std::string, double> timings_ms;
  /// Stable schema: record, output, distortion {l1, l2, linf} (first cage), cages[], timings_ms.
  nlohmann::json to_json() const;
};

/// Default record path for an output: `<output>.cagemark.json`.
std::string default_record_path(const std::string& output);

EmbedReport embed_file(const EmbedOptions& options);

}  // namespace cagemark
