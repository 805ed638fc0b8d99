#pragma once
/// \file collusion.h
/// Collusion-aware identification: is a suspect the average of several recipients' copies of one
/// asset, and which recipients can be named with a provable false-alarm bound?
///
/// Averaging c copies averages their soft code words: positions where the colluders' code words
/// agree keep ±1, the others shrink towards 0 (two colluders: erased). The test works on the
/// soft code word s of the suspect (watermark/mark.h) and the ±1 code words x_k of the group's
/// members (every recipient of the asset; same plan, same keyed tables):
///
/// 1. **Screen.** p0_k = P[score(s, X) >= score(s, x_k)], score(r, x) = Σ r_i x_i on a fixed
///    integer grid, X the code word of a uniformly random message. The recipient messages are
///    keyed (HMAC of the recipient id), so an innocent's code word is such an X, independent of
///    the suspect; the tail is computed exactly by dynamic programming over the code's trellis
///    (all 2^k messages, no Gaussian approximation). S = {k : p0_k <= screen}.
/// 2. **Conditional test.** For each member k, the other screened members J = S \ {k} (and
///    those sharing k's message) are explained away: r = s − X_J β (least squares), and
///    p_k = P[score(r, X) >= score(r, x_k)], exactly as above. For an innocent k, J and r do not
///    depend on k's message, so p_k is a valid p-value; a colluder's code word is what remains.
/// 3. **Bound.** Named when p_k × N < threshold, N = the records searched (one hypothesis per
///    record of the search list, as for 1:N identification). The map (symmetric cages) is chosen
///    blind, by the soft word's energy, so it costs no factor.
///
/// Two averaged copies leave the other colluder's word exactly (p ≈ 2^-k); three leave the third
/// after the two others are removed. With k = 32 bits and N = 1,000, 2^-32 · N = 2.3e-7: a 1e-6
/// threshold is reachable, with little room — larger registries want --bits 64.
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/prf.h"
#include "registry/registry.h"
#include "watermark/mark.h"
#include "watermark/options.h"

namespace cagemark {

struct CollusionOptions {
  double threshold = 1e-6;  ///< on the corrected probability
  double screen = 0;        ///< screen level for p0; 0 = min(1e-3, 0.1 / members)
};

struct Colluder {
  std::int64_t record_id = 0;
  std::string message_hex, recipient, asset;
  double false_alarm_probability = 1;  ///< p_k × records searched (capped at 1)
  double p = 1;                        ///< p_k alone
  double screen_p = 1;                 ///< p0_k
  std::size_t explained_by = 0;        ///< |J|: other screened members removed first
};

struct CollusionReport {
  bool tested = false;
  std::size_t members = 0;      ///< recipients of the asset tested
  std::size_t screened = 0;     ///< |S|
  double records_searched = 0;  ///< the correction factor N
  std::vector<Colluder> named;  ///< false_alarm_probability < threshold, most significant first
  nlohmann::json to_json() const;
};

/// Exact tail of score(r, X) over a uniformly random k-bit message (X its code word under the
/// plan: scrambled, convolutional with zero tail, or repeated). score uses r rounded to a grid of
/// about 8,000 steps; tail(x) = P[score(r, X) >= score(r, x)] for any code word x.
class CodewordTail {
 public:
  CodewordTail(const Plan& plan, const std::vector<double>& r);
  double tail(const std::vector<double>& x_pm1) const;  ///< x as ±1 values
 private:
  std::vector<long> q_;
  std::vector<double> tail_;  ///< index score + offset_
  long offset_ = 0;
};

/// The test above for one group. `soft`: one soft code word per candidate map of the suspect
/// (the highest-energy one is used); `messages_hex`: the members' messages (index = member).
/// Empty report (tested = false) when there is nothing to test.
CollusionReport test_collusion(const Plan& plan, const Bytes& key,
                               const std::vector<std::vector<double>>& soft,
                               const std::vector<std::int64_t>& record_ids,
                               const std::vector<std::string>& messages_hex,
                               double records_searched, const CollusionOptions& options = {});

/// The same for one registry group: the members' messages and the suspect's extraction per map.
/// Not tested (an empty report) for a group of one record.
CollusionReport test_group_collusion(const Plan& plan, const Bytes& key,
                                     const std::vector<Extraction>& decoded,
                                     const std::vector<CageCandidate>& members,
                                     double records_searched, double threshold);

/// Keeps the more significant of two reports (the one naming more, then the smaller best
/// probability) in `best`.
void keep_stronger(CollusionReport& best, CollusionReport candidate);

/// Fills recipient and asset of the named colluders from the registry (no-op without one).
void name_colluders(CollusionReport& report, Registry* registry);

}  // namespace cagemark
