#pragma once
/// \file evidence_cli.h
/// The evidence commands — `keygen`, `record check`, `timestamp request|attach`, `registry
/// check`, `dispute` — and the evidence flags of `embed` (--signing-key, --tsa-url) and `verify`
/// (--public-key, --tsa-cert). CLI11 wiring lives in evidence_cli.cpp; cli.cpp constructs one
/// EvidenceCli after its own commands, calls prepare() before running embed/verify, and run().
#include <memory>
#include <optional>
#include <ostream>
#include <string>

#include "evidence/identity.h"
#include "pipeline/embed.h"
#include "pipeline/verify.h"

namespace CLI {
class App;
}

namespace cagemark {

class EvidenceCli {
 public:
  /// Adds the commands to `app` and the flags to its `embed`, `verify` and `registry` commands,
  /// bound to `eo` and `vo`.
  EvidenceCli(CLI::App& app, EmbedOptions& eo, VerifyOptions& vo);
  ~EvidenceCli();
  /// After parsing: loads the signing key named by --signing-key into the embed options.
  void prepare(std::ostream& err);
  /// Runs the evidence command that was selected, or nullopt when none was.
  std::optional<int> run(std::ostream& out, std::ostream& err);
  /// `registry import --signing-key`: the key that signs the imported rows (null when not given).
  std::shared_ptr<const IdentityKey> import_signer() const;

  struct State;  ///< the parsed flags (evidence_cli.cpp)

 private:
  std::unique_ptr<State> s_;
};

}  // namespace cagemark
