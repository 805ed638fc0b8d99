#pragma once
/// \file attack.h
/// `cagemark attack`: a chain of attacks (attacks/registry.h) applied to every cage of an asset,
/// in order, from one deterministic random stream, and the attacked asset written.
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "attacks/registry.h"

namespace cagemark {

/// One attack of a chain with its value (ignored by attacks that take none).
struct AttackStep {
  AttackKind kind;
  double value = 0;
};

struct AttackOptions {
  std::string input, output;
  std::vector<AttackStep> steps;
  std::uint64_t seed = 1;  ///< seed of the attack RNG (DetRng)
};

struct AttackReport {
  std::string output;
  nlohmann::json applied = nlohmann::json::array();  ///< one object per step, e.g. {"noise": 0.01}
  std::uint64_t seed = 1;
  std::vector<std::string> files;  ///< every file written, output first
  /// {"output", "attacks", "seed"}.
  nlohmann::json to_json() const;
};

/// Reads `input`, applies the chain to every cage in mesh order and writes `output` (the asset's
/// own writer when the connectivity is unchanged, else a fresh file without tags).
/// UsageError for an empty chain, output = input or an unknown output extension.
AttackReport attack_file(const AttackOptions& options);

}  // namespace cagemark
