#pragma once
/// \file dispute.h
/// `cagemark dispute`: several parties claim one asset. Each discloses to the arbiter its record,
/// its watermark key and (ideally) its public identity key; the arbiter trusts the TSA
/// certificates it gives. For every claim: is the record authentic and non-invertible (MAC with
/// the disclosed key, salt = digest of the recorded original), signed by the claimant's key,
/// timestamped — and is the claimant's mark in the asset, and in each other claimant's recorded
/// original? A mark of A in B's original, but not B's in A's, shows that B's "original" was made
/// from A's marked asset: A was first. Signed times order claims the marks cannot. When the
/// evidence does not decide (or contradicts itself), the verdict is "undecided", never a guess.
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/prf.h"
#include "pipeline/verify.h"

namespace cagemark {

struct Claim {
  std::string id;          ///< the claimant's name in the report
  std::string record;      ///< record file
  Bytes key;               ///< the disclosed watermark key
  std::string public_key;  ///< PEM public key file; empty = identity not checked
  std::vector<std::string>
      tsa_certs;  ///< trust anchors for this claim's token (plus the shared ones)
};

struct DisputeOptions {
  std::string asset;
  std::vector<Claim> claims;
  std::vector<std::string> tsa_certs;  ///< trusted for every claim
  double threshold = kDefaultThreshold;
  Align align = Align::Affine;
  SpectralOptions spectral;
};

/// One mark looked for in one cage set.
struct MarkFinding {
  bool detected = false;
  std::size_t bits_matched = 0, bits_total = 0;
  double false_alarm_probability = 1;
  std::string correspondence;  ///< how the cages were matched ("none": they could not be)
  nlohmann::json to_json() const;
};

struct ClaimResult {
  std::string id, record;
  bool refused = false;  ///< the record cannot be a claim (forged, edited, wrong key)
  std::string refusal;
  bool digest_ok = false, signature_ok = false, time_verified = false;
  std::string digest, signature, timestamp;  ///< "ok" or why not
  std::string signed_time;                   ///< verified token time (ISO 8601 UTC)
  std::string fingerprint;
  MarkFinding mark_in_asset;
  std::map<std::string, MarkFinding> mark_in_other_originals;  ///< by other claim id
  std::vector<std::string> notes;
  nlohmann::json to_json() const;
};

struct DisputeVerdict {
  std::string first = "undecided";  ///< a claim id or "undecided"
  std::vector<std::string> reasons;
};

struct DisputeReport {
  std::string asset;
  std::vector<ClaimResult> claims;
  DisputeVerdict verdict;
  nlohmann::json to_json() const;
};

/// Runs the dispute. UsageError for fewer than two claims or duplicate ids; InputError when the
/// asset cannot be read. A claim whose record cannot be checked is reported refused, not thrown.
DisputeReport run_dispute(const DisputeOptions& options);

/// The verdict from the per-claim findings (exposed for tests of the decision rule).
DisputeVerdict decide(const std::vector<ClaimResult>& claims);

}  // namespace cagemark
