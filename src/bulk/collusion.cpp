#include "bulk/collusion.h"

#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <map>

#include "core/bits.h"
#include "core/error.h"
#include "ecc/convolutional.h"
#include "registry/registry.h"
#include "watermark/codec.h"
#include "watermark/plan.h"

namespace cagemark {

namespace {

/// Steps of the score grid: fine enough that rounding changes no ranking that matters (a code
/// bit's soft value moves by < 1/4000 of the total), small enough for a fast trellis pass.
constexpr double kGridSteps = 4096;

/// Distribution over integer scores, as probabilities indexed by score + offset.
using Distribution = std::vector<double>;

/// Adds `w` (shift right) or `−w` with probability `p` each into `out`.
void add_shifted(const Distribution& in, long w, double p, Distribution& out) {
  const long n = static_cast<long>(in.size());
  for (long i = 0; i < n; ++i) {
    if (in[static_cast<std::size_t>(i)] == 0) continue;
    const long j = i + w;
    if (j >= 0 && j < n) out[static_cast<std::size_t>(j)] += p * in[static_cast<std::size_t>(i)];
  }
}

/// Convolutional code: the trellis over the k message bits and the K − 1 zero tail bits; the
/// register holds the current input in bit K − 1 and the state below it (convolutional.h).
Distribution conv_distribution(const ConvCode& code, std::size_t k, const std::vector<long>& q,
                               long offset) {
  const int K = code.constraint_length;
  const std::size_t states = std::size_t{1} << (K - 1), nout = code.generators.size();
  const std::size_t steps = k + static_cast<std::size_t>(K - 1),
                    width = static_cast<std::size_t>(2 * offset + 1);
  std::vector<Distribution> dist(states, Distribution(width, 0.0)), next = dist;
  dist[0][static_cast<std::size_t>(offset)] = 1.0;
  for (std::size_t t = 0; t < steps; ++t) {
    for (auto& d : next) std::fill(d.begin(), d.end(), 0.0);
    const bool free_bit = t < k;
    for (std::uint32_t s = 0; s < states; ++s) {
      if (std::all_of(dist[s].begin(), dist[s].end(), [](double v) { return v == 0; })) continue;
      for (std::uint32_t u = 0; u < (free_bit ? 2u : 1u); ++u) {
        const std::uint32_t reg = (u << (K - 1)) | s;
        long w = 0;
        for (std::size_t j = 0; j < nout; ++j) {
          std::uint32_t taps = reg & code.generators[j], parity = 0;
          for (; taps; taps >>= 1) parity ^= taps & 1u;
          w += parity ? q[t * nout + j] : -q[t * nout + j];
        }
        add_shifted(dist[s], w, free_bit ? 0.5 : 1.0, next[reg >> 1]);
      }
    }
    std::swap(dist, next);
  }
  return dist[0];  // terminated: every path ends in state 0
}

/// Repetition code (code bit i = message bit i mod k): independent message bits, each adding
/// ±(sum of its positions' weights).
Distribution repetition_distribution(std::size_t k, const std::vector<long>& q, long offset) {
  std::vector<long> w(k, 0);
  for (std::size_t i = 0; i < q.size(); ++i) w[i % k] += q[i];
  Distribution d(static_cast<std::size_t>(2 * offset + 1), 0.0), next = d;
  d[static_cast<std::size_t>(offset)] = 1.0;
  for (long wj : w) {
    std::fill(next.begin(), next.end(), 0.0);
    add_shifted(d, wj, 0.5, next);
    add_shifted(d, -wj, 0.5, next);
    std::swap(d, next);
  }
  return d;
}

std::vector<double> pm1(const Bits& b) {
  std::vector<double> x(b.size());
  for (std::size_t i = 0; i < b.size(); ++i) x[i] = b[i] ? 1.0 : -1.0;
  return x;
}

/// s minus its least-squares fit by the columns x_j, j in J.
std::vector<double> residual(const std::vector<double>& s,
                             const std::vector<const std::vector<double>*>& J) {
  if (J.empty()) return s;
  const auto m = static_cast<Eigen::Index>(s.size());
  Eigen::MatrixXd X(m, static_cast<Eigen::Index>(J.size()));
  for (std::size_t j = 0; j < J.size(); ++j)
    for (Eigen::Index i = 0; i < m; ++i)
      X(i, static_cast<Eigen::Index>(j)) = (*J[j])[static_cast<std::size_t>(i)];
  const Eigen::VectorXd y = Eigen::Map<const Eigen::VectorXd>(s.data(), m);
  const Eigen::VectorXd beta = X.colPivHouseholderQr().solve(y);
  const Eigen::VectorXd r = y - X * beta;
  return std::vector<double>(r.data(), r.data() + m);
}

double energy(const std::vector<double>& s) {
  double e = 0;
  for (double v : s) e += v * v;
  return e;
}

}  // namespace

CodewordTail::CodewordTail(const Plan& plan, const std::vector<double>& r) {
  if (r.size() != plan.code_length)
    throw InternalError("CodewordTail: " + std::to_string(r.size()) + " soft values for a " +
                        std::to_string(plan.code_length) + "-bit code word");
  double total = 0;
  for (double v : r) total += std::abs(v);
  const double scale = total > 0 ? kGridSteps / total : 0.0;
  q_.resize(r.size());
  long sum = 0;
  for (std::size_t i = 0; i < r.size(); ++i) {
    q_[i] = std::lround(r[i] * scale);
    sum += std::abs(q_[i]);
  }
  offset_ = sum;
  const Distribution d = plan.code == CodeKind::Convolutional
                             ? conv_distribution(plan.conv, plan.bits, q_, offset_)
                             : repetition_distribution(plan.bits, q_, offset_);
  tail_.assign(d.size() + 1, 0.0);
  for (std::size_t i = d.size(); i-- > 0;) tail_[i] = tail_[i + 1] + d[i];
}

double CodewordTail::tail(const std::vector<double>& x) const {
  long score = 0;
  for (std::size_t i = 0; i < q_.size(); ++i) score += x[i] > 0 ? q_[i] : -q_[i];
  const long idx = score + offset_;
  if (idx <= 0) return 1.0;
  if (idx >= static_cast<long>(tail_.size())) return 0.0;
  return std::min(1.0, tail_[static_cast<std::size_t>(idx)]);
}

nlohmann::json CollusionReport::to_json() const {
  nlohmann::json j;
  j["tested"] = tested;
  j["members"] = members;
  j["screened"] = screened;
  j["records_searched"] = records_searched;
  nlohmann::json n = nlohmann::json::array();
  for (const Colluder& c : named)
    n.push_back({{"record_id", c.record_id},
                 {"recipient", c.recipient},
                 {"asset", c.asset},
                 {"message", c.message_hex},
                 {"false_alarm_probability", c.false_alarm_probability},
                 {"p", c.p},
                 {"screen_p", c.screen_p},
                 {"explained_by", c.explained_by}});
  j["colluders"] = n;
  return j;
}

CollusionReport test_collusion(const Plan& plan, const Bytes& key,
                               const std::vector<std::vector<double>>& soft,
                               const std::vector<std::int64_t>& record_ids,
                               const std::vector<std::string>& messages_hex,
                               double records_searched, const CollusionOptions& o) {
  CollusionReport rep;
  if (soft.empty() || messages_hex.empty() || record_ids.size() != messages_hex.size()) return rep;
  // The map with the most soft energy: a choice blind to every member's message.
  std::size_t best_map = 0;
  for (std::size_t m = 1; m < soft.size(); ++m)
    if (energy(soft[m]) > energy(soft[best_map])) best_map = m;
  const std::vector<double>& s = soft[best_map];
  if (!(energy(s) > 0)) return rep;
  // The interleavers are the asset's; the scrambler mask is each member's own (bound to its
  // message, codec.h), so an innocent's code word is still that of a uniformly random word.
  KeyedTables t = keyed_tables(plan, key, Bits(plan.bits, 0));
  // Members by distinct message (two records of one message are one hypothesis).
  std::map<std::string, std::vector<std::size_t>> by_message;
  for (std::size_t k = 0; k < messages_hex.size(); ++k) by_message[messages_hex[k]].push_back(k);
  std::vector<std::string> distinct;
  std::vector<std::vector<double>> x;
  for (const auto& [hex, members] : by_message) {
    distinct.push_back(hex);
    const Bits message = hex_to_bits(hex, plan.bits);
    t.mask = scramble_mask(plan, key, message);
    x.push_back(pm1(encode_message(plan, message, t)));
  }
  rep.tested = true;
  rep.members = messages_hex.size();
  rep.records_searched = std::max(records_searched, static_cast<double>(messages_hex.size()));
  const double screen =
      o.screen > 0 ? o.screen : std::min(1e-3, 0.1 / static_cast<double>(distinct.size()));
  const CodewordTail single(plan, s);
  std::vector<double> p0(distinct.size());
  std::vector<std::size_t> S;
  for (std::size_t k = 0; k < distinct.size(); ++k) {
    p0[k] = single.tail(x[k]);
    if (p0[k] <= screen) S.push_back(k);
  }
  rep.screened = S.size();
  // Residual after the screened members other than k: one for the unscreened (J = S), one per
  // screened member (J = S \ {k}).
  auto conditioned = [&](std::size_t skip) {
    std::vector<const std::vector<double>*> J;
    for (std::size_t j : S)
      if (j != skip) J.push_back(&x[j]);
    return J;
  };
  const CodewordTail rest(plan, residual(s, conditioned(distinct.size())));
  std::map<std::size_t, CodewordTail> own;
  for (std::size_t k : S) own.emplace(k, CodewordTail(plan, residual(s, conditioned(k))));
  for (std::size_t k = 0; k < distinct.size(); ++k) {
    const auto it = own.find(k);
    const double p = it != own.end() ? it->second.tail(x[k]) : rest.tail(x[k]);
    const double fap = std::min(1.0, p * rep.records_searched);
    if (!(fap < o.threshold)) continue;
    for (std::size_t member : by_message[distinct[k]]) {
      Colluder c;
      c.record_id = record_ids[member];
      c.message_hex = distinct[k];
      c.false_alarm_probability = fap;
      c.p = p;
      c.screen_p = p0[k];
      c.explained_by = it != own.end() ? S.size() - 1 : S.size();
      rep.named.push_back(c);
    }
  }
  std::stable_sort(rep.named.begin(), rep.named.end(), [](const Colluder& a, const Colluder& b) {
    return a.false_alarm_probability < b.false_alarm_probability;
  });
  return rep;
}

namespace {

/// The collusion test on one of the plan's marks (`part`: Whole, or an invariant-layout plan's
/// Carriers / Spectral values of every reading that has them).
CollusionReport test_part(const Plan& plan, MarkPart part, const Bytes& key,
                          const std::vector<Extraction>& decoded,
                          const std::vector<std::int64_t>& ids,
                          const std::vector<std::string>& messages, double records_searched,
                          const CollusionOptions& o) {
  std::vector<std::vector<double>> soft;
  for (const Extraction& e : decoded) {
    if (e.no_signal) continue;
    std::vector<double> s = part_soft(e, part);
    if (!s.empty()) soft.push_back(std::move(s));
  }
  if (soft.empty()) return {};
  const Plan p = part == MarkPart::Carriers   ? carrier_part(plan)
                 : part == MarkPart::Spectral ? spectral_part(plan)
                                              : plan;
  return test_collusion(p, key, soft, ids, messages, records_searched, o);
}

}  // namespace

CollusionReport test_group_collusion(const Plan& plan, const Bytes& key,
                                     const std::vector<Extraction>& decoded,
                                     const std::vector<CageCandidate>& members,
                                     double records_searched, double threshold) {
  if (members.size() < 2) return {};
  std::vector<std::int64_t> ids;
  std::vector<std::string> messages;
  for (const CageCandidate& m : members) {
    ids.push_back(m.record_id);
    messages.push_back(m.message_hex);
  }
  CollusionOptions o;
  o.threshold = threshold;
  if (plan.layout != Layout::Invariant)
    return test_part(plan, MarkPart::Whole, key, decoded, ids, messages, records_searched, o);
  // An invariant-layout plan holds two marks: each is tested on its own values (a joint reading
  // has both), every record twice, so each test's probabilities carry twice the records
  // (Bonferroni), and the report naming more colluders (then the surer) is kept.
  CollusionReport best;
  for (MarkPart part : {MarkPart::Carriers, MarkPart::Spectral})
    keep_stronger(best,
                  test_part(plan, part, key, decoded, ids, messages, 2 * records_searched, o));
  return best;
}

void keep_stronger(CollusionReport& best, CollusionReport c) {
  if (!c.tested) return;
  const auto best_p = [](const CollusionReport& r) {
    return r.named.empty() ? 2.0 : r.named.front().false_alarm_probability;
  };
  if (!best.tested || c.named.size() > best.named.size() ||
      (c.named.size() == best.named.size() && best_p(c) < best_p(best)))
    best = std::move(c);
}

void name_colluders(CollusionReport& report, Registry* registry) {
  if (!registry) return;
  for (Colluder& c : report.named)
    if (auto e = registry->entry(c.record_id)) {
      c.recipient = e->recipient;
      c.asset = e->asset;
    }
}

}  // namespace cagemark
