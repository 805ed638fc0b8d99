#include "watermark/codec.h"

#include "core/error.h"
#include "ecc/convolutional.h"
#include "ecc/repetition.h"

namespace cagemark {

Bits scramble_mask(const Plan& plan, const Bytes& key, const Bits& message) {
  Bits mask(plan.bits, 0);
  if (!plan.scramble) return mask;
  // Format 1 keyed the mask by the salt alone; format 2 also by the message it scrambles.
  const std::string label = plan.bind_message
                                ? "cagemark/v2/scramble/" + plan.salt + "/" +
                                      std::to_string(plan.bits) + "/" + bits_to_hex(message)
                                : "cagemark/v1/scramble/" + plan.salt;
  KeyedStream ks(key, label);
  std::uint64_t v = ks.next_u64();
  for (std::size_t i = 0; i < plan.bits; ++i) mask[i] = static_cast<std::uint8_t>((v >> i) & 1);
  return mask;
}

KeyedTables keyed_tables(const Plan& plan, const Bytes& key, const Bits& message) {
  KeyedTables t;
  const std::size_t copies = plan.copies();
  for (int axis = 0; axis < 3; ++axis)
    for (std::size_t c = 0; c < copies; ++c)
      t.perms.push_back(make_interleaver(key,
                                         "cagemark/v1/interleaver/" + plan.salt + "/" +
                                             std::to_string(axis) + "/" + std::to_string(c),
                                         plan.code_length));
  t.mask = scramble_mask(plan, key, message);
  return t;
}

Bits encode_message(const Plan& plan, const Bits& message, const KeyedTables& t) {
  if (message.size() != plan.bits)
    throw InternalError("message has " + std::to_string(message.size()) + " bits, plan expects " +
                        std::to_string(plan.bits));
  Bits m = message;
  for (std::size_t i = 0; i < m.size(); ++i) m[i] ^= t.mask[i];
  if (plan.code == CodeKind::Convolutional) return conv_encode(plan.conv, m);
  return repetition_encode(m, plan.code_length);
}

Eigen::MatrixXd modulation_delta(const Plan& plan, const Bits& codeword, const KeyedTables& t) {
  const std::size_t m = plan.code_length, used = plan.used(), copies = plan.copies();
  Eigen::MatrixXd delta(static_cast<Eigen::Index>(used), 3);
  for (int axis = 0; axis < 3; ++axis)
    for (std::size_t j = 0; j < used; ++j) {
      const Interleaver& p = t.perm(axis, j / m, copies);
      const double b = codeword[p.perm[j % m]] ? 1.0 : -1.0;                      // Eq. 16
      delta(static_cast<Eigen::Index>(j), axis) = b * plan.alpha * plan.beta[j];  // Eq. 17
    }
  return delta;
}

std::vector<double> soft_codeword(const Plan& plan, const Eigen::MatrixXd& diff,
                                  const KeyedTables& t) {
  const std::size_t m = plan.code_length, used = plan.used(), copies = plan.copies();
  std::vector<double> num(m, 0.0), den(m, 0.0);
  const double alpha = plan.alpha > 0 ? plan.alpha : 1.0;
  for (int axis = 0; axis < 3; ++axis)
    for (std::size_t j = 0; j < used; ++j) {
      const std::size_t bit = t.perm(axis, j / m, copies).perm[j % m];
      const double d = diff(static_cast<Eigen::Index>(j), axis), beta = plan.beta[j];
      if (plan.weighted_combining) {
        num[bit] += beta * d / alpha;
        den[bit] += beta * beta;
      } else {
        num[bit] += d / (alpha * beta);  // Eq. 18
        den[bit] += 1.0;                 // Eq. 19: mean over the three axes (and copies)
      }
    }
  std::vector<double> soft(m);
  for (std::size_t i = 0; i < m; ++i) soft[i] = den[i] > 0 ? num[i] / den[i] : 0.0;
  return soft;
}

Bits decode_message(const Plan& plan, const std::vector<double>& soft, const KeyedTables& t) {
  Bits m = plan.code == CodeKind::Convolutional ? viterbi_decode(plan.conv, soft, plan.bits)
                                                : repetition_decode(soft, plan.bits);
  for (std::size_t i = 0; i < m.size(); ++i) m[i] ^= t.mask[i];
  return m;
}

}  // namespace cagemark
