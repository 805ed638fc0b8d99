// Tests of src/ecc: convolutional code + Viterbi (paper §3.3), repetition baseline, interleavers.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/prf.h"
#include "ecc/convolutional.h"
#include "ecc/interleaver.h"
#include "ecc/joint.h"
#include "ecc/repetition.h"

using namespace cagemark;

namespace {

Bits bits_of(const std::string& s) {
  Bits b;
  for (char c : s) b.push_back(c == '1' ? 1 : 0);
  return b;
}

std::string str_of(const Bits& b) {
  std::string s;
  for (auto x : b) s.push_back(x ? '1' : '0');
  return s;
}

Bits random_bits(DetRng& rng, std::size_t k) {
  Bits b(k);
  for (auto& x : b) x = static_cast<std::uint8_t>(rng.below(2));
  return b;
}

std::vector<double> to_pm1(const Bits& c) {  // Eq. (16)
  std::vector<double> s(c.size());
  for (std::size_t j = 0; j < c.size(); ++j) s[j] = c[j] ? 1.0 : -1.0;
  return s;
}

double correlation(const std::vector<double>& soft, const Bits& c) {
  double m = 0.0;
  for (std::size_t j = 0; j < c.size(); ++j) m += c[j] ? soft[j] : -soft[j];
  return m;
}

std::size_t hamming(const Bits& a, const Bits& b) { return a.size() - count_equal(a, b); }

ConvCode code_of(int K, std::vector<std::uint32_t> g, bool terminate) {
  ConvCode c;
  c.constraint_length = K;
  c.generators = std::move(g);
  c.terminate = terminate;
  return c;
}

// The codes exercised throughout: the paper's K=3 codes and the standard K=7 ones.
std::vector<ConvCode> test_codes(bool terminate) {
  return {code_of(3, {07, 05}, terminate), code_of(3, {05, 07, 07}, terminate),
          code_of(7, {0171, 0133}, terminate), code_of(7, {0133, 0171, 0165}, terminate)};
}

double q_function(double x) { return 0.5 * std::erfc(x / std::sqrt(2.0)); }

}  // namespace

// ---------------------------------------------------------------- convolutional code

TEST(ConvCode, PaperExampleEncodeUnterminated) {
  ConvCode c = default_code(2);
  c.terminate = false;
  EXPECT_EQ(str_of(conv_encode(c, bits_of("1011"))), "11100001");  // paper §3.3.2: 11 10 00 01
  EXPECT_EQ(coded_length(c, 4), 8u);
}

TEST(ConvCode, PaperExampleEncodeTerminated) {
  // After 1011 the state is U_{n-1}U_{n-2} = 11; the two tail zeros emit 01 then 11.
  const ConvCode c = default_code(2);
  EXPECT_EQ(str_of(conv_encode(c, bits_of("1011"))), "111000010111");
  EXPECT_EQ(coded_length(c, 4), 12u);
}

TEST(ConvCode, PaperExampleHardDecode) {
  ConvCode c = default_code(2);
  c.terminate = false;
  const Bits received = bits_of("11000001");  // 11100001 with the third bit flipped (Fig. 6)
  const Bits decoded = viterbi_decode_hard(c, received, 4);
  EXPECT_EQ(str_of(decoded), "1011");
  EXPECT_EQ(hamming(conv_encode(c, decoded), received), 1u);  // D_H = 1 as in Fig. 6
}

TEST(ConvCode, PaperExampleSoftDecode) {
  ConvCode c = default_code(2);
  c.terminate = false;
  EXPECT_EQ(str_of(viterbi_decode(c, to_pm1(bits_of("11000001")), 4)), "1011");
}

TEST(ConvCode, ImpulseResponseFollowsGeneratorConvention) {
  // A lone 1 walks from the MSB (current input) to the LSB of every generator:
  // 171 = 1 111 001, 133 = 1 011 011 (octal -> binary), interleaved per step.
  const ConvCode c = code_of(7, {0171, 0133}, true);
  EXPECT_EQ(str_of(conv_encode(c, bits_of("1"))), "11101111000111");
  const ConvCode c3 = default_code(3);  // 5 = 101, 7 = 111, 7 = 111
  EXPECT_EQ(str_of(conv_encode(c3, bits_of("1"))), "111011111");
}

TEST(ConvCode, EncoderIsLinear) {
  DetRng rng(11);
  for (const ConvCode& c : test_codes(true)) {
    for (int trial = 0; trial < 20; ++trial) {
      const Bits a = random_bits(rng, 40), b = random_bits(rng, 40);
      Bits x(40);
      for (std::size_t i = 0; i < 40; ++i) x[i] = a[i] ^ b[i];
      const Bits ca = conv_encode(c, a), cb = conv_encode(c, b), cx = conv_encode(c, x);
      for (std::size_t j = 0; j < cx.size(); ++j) ASSERT_EQ(cx[j], ca[j] ^ cb[j]);
    }
  }
}

TEST(ConvCode, DefaultCodes) {
  const ConvCode c2 = default_code(2), c3 = default_code(3);
  EXPECT_EQ(c2.constraint_length, 3);
  EXPECT_EQ(c2.generators, (std::vector<std::uint32_t>{07, 05}));
  EXPECT_TRUE(c2.terminate);
  EXPECT_EQ(c3.constraint_length, 3);
  EXPECT_EQ(c3.generators, (std::vector<std::uint32_t>{05, 07, 07}));
  // Paper's set-up: 32 bits at rate 1/3 -> (32 + 2) * 3 code bits with the zero tail.
  EXPECT_EQ(coded_length(c3, 32), 102u);
  EXPECT_EQ(coded_length(c2, 32), 68u);
  EXPECT_THROW(default_code(4), UsageError);
  EXPECT_THROW(default_code(1), UsageError);
}

TEST(ConvCode, ValidateRejectsBadCodes) {
  EXPECT_NO_THROW(validate(code_of(2, {3, 1}, true)));
  EXPECT_NO_THROW(validate(code_of(9, {0561, 0753}, true)));
  EXPECT_NO_THROW(validate(code_of(3, {07, 05, 07, 05}, false)));
  EXPECT_THROW(validate(code_of(1, {1, 1}, true)), UsageError);                // K too small
  EXPECT_THROW(validate(code_of(10, {01761, 01317}, true)), UsageError);       // K too large
  EXPECT_THROW(validate(code_of(3, {07}, true)), UsageError);                  // rate 1/1
  EXPECT_THROW(validate(code_of(3, {07, 05, 07, 05, 07}, true)), UsageError);  // rate 1/5
  EXPECT_THROW(validate(code_of(3, {07, 0}, true)), UsageError);               // zero generator
  EXPECT_THROW(validate(code_of(3, {017, 05}, true)), UsageError);             // 4 bits for K=3
  EXPECT_THROW(validate(code_of(3, {03, 01}, true)), UsageError);              // never taps U_n
  EXPECT_THROW(validate(code_of(3, {06, 04}, true)), UsageError);              // never taps U_{n-2}
  EXPECT_THROW(validate(code_of(3, {05, 03}, true)), UsageError);  // 1+D^2, D+D^2: catastrophic
  EXPECT_THROW(validate(code_of(3, {07, 07}, true)), UsageError);  // identical: catastrophic
  try {
    validate(code_of(3, {05, 03}, true));
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("catastrophic"), std::string::npos) << e.what();
  }
}

TEST(ConvCode, RejectsBadInputs) {
  const ConvCode c = default_code(2);
  EXPECT_THROW(conv_encode(c, Bits{1, 2, 0}), UsageError);
  EXPECT_THROW(viterbi_decode(c, std::vector<double>(11, 1.0), 4), UsageError);  // needs 12
  EXPECT_THROW(viterbi_decode_hard(c, Bits(13, 0), 4), UsageError);
  Bits bad(12, 0);
  bad[5] = 7;
  EXPECT_THROW(viterbi_decode_hard(c, bad, 4), UsageError);
  std::vector<double> nan(12, 0.5);
  nan[3] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(viterbi_decode(c, nan, 4), UsageError);
  nan[3] = std::numeric_limits<double>::infinity();
  EXPECT_THROW(viterbi_decode(c, nan, 4), UsageError);
}

TEST(ConvCode, RoundTripWithoutNoise) {
  DetRng rng(1);
  for (bool terminate : {true, false}) {
    for (const ConvCode& c : test_codes(terminate)) {
      for (std::size_t k = 1; k <= 64; ++k) {
        const Bits m = random_bits(rng, k);
        const Bits code = conv_encode(c, m);
        ASSERT_EQ(code.size(), coded_length(c, k));
        ASSERT_EQ(viterbi_decode(c, to_pm1(code), k), m)
            << "K=" << c.constraint_length << " k=" << k;
        ASSERT_EQ(viterbi_decode_hard(c, code, k), m) << "K=" << c.constraint_length << " k=" << k;
        // Scaling the soft values by any positive factor must not change the decision.
        std::vector<double> scaled = to_pm1(code);
        for (double& v : scaled) v *= 0.003;
        ASSERT_EQ(viterbi_decode(c, scaled, k), m);
      }
    }
  }
}

TEST(ConvCode, EmptyMessage) {
  const ConvCode c = default_code(2);
  EXPECT_EQ(str_of(conv_encode(c, Bits{})), "0000");  // only the tail
  EXPECT_TRUE(viterbi_decode(c, std::vector<double>(4, 0.3), 0).empty());
}

TEST(ConvCode, AllErasuresDecodeToZeros) {
  // Documented tie rule: equal metrics keep the predecessor with oldest bit 0, lowest final state.
  for (bool terminate : {true, false})
    for (const ConvCode& c : test_codes(terminate))
      EXPECT_EQ(viterbi_decode(c, std::vector<double>(coded_length(c, 20), 0.0), 20), Bits(20, 0));
}

TEST(ConvCode, CorrectsErrorsUpToHalfFreeDistance) {
  // (7,5) has free distance 5: any 2 bit errors in a terminated word are corrected.
  const ConvCode c = default_code(2);
  DetRng rng(5);
  for (int trial = 0; trial < 300; ++trial) {
    const Bits m = random_bits(rng, 16);
    Bits r = conv_encode(c, m);
    const std::size_t a = rng.below(r.size());
    std::size_t b = rng.below(r.size() - 1);
    if (b >= a) ++b;
    r[a] ^= 1;
    r[b] ^= 1;
    ASSERT_EQ(viterbi_decode_hard(c, r, 16), m) << "errors at " << a << ", " << b;
  }
}

TEST(ConvCode, SoftViterbiEqualsBruteForceMaximumLikelihood) {
  std::vector<ConvCode> codes;
  for (bool terminate : {true, false}) {
    for (const ConvCode& c : test_codes(terminate)) codes.push_back(c);
    codes.push_back(code_of(2, {3, 1}, terminate));
    codes.push_back(code_of(9, {0561, 0753}, terminate));
  }
  DetRng rng(2024);
  int cases = 0, disagreements_with_sent = 0;
  for (int trial = 0; trial < 24; ++trial) {
    for (const ConvCode& c : codes) {
      const std::size_t k = 1 + trial % 10;
      const Bits sent = random_bits(rng, k);
      std::vector<double> soft = to_pm1(conv_encode(c, sent));
      for (double& v : soft) v += 1.1 * rng.normal();  // heavy noise so decisions are non-trivial
      double best = -std::numeric_limits<double>::infinity();
      Bits best_msg;
      for (std::uint32_t v = 0; v < (1u << k); ++v) {
        Bits m(k);
        for (std::size_t i = 0; i < k; ++i) m[i] = (v >> i) & 1u;
        const double score = correlation(soft, conv_encode(c, m));
        if (score > best) {
          best = score;
          best_msg = m;
        }
      }
      const Bits dec = viterbi_decode(c, soft, k);
      ASSERT_EQ(dec, best_msg) << "K=" << c.constraint_length << " k=" << k << " trial " << trial;
      ASSERT_NEAR(correlation(soft, conv_encode(c, dec)), best, 1e-9);
      disagreements_with_sent += dec != sent;
      ++cases;
    }
  }
  EXPECT_GE(cases, 200);
  // The noise must actually make the ML decision differ from the sent message sometimes,
  // otherwise the comparison would only test noise-free decoding.
  EXPECT_GE(disagreements_with_sent, 20);
}

TEST(ConvCode, HardViterbiReachesMinimumHammingDistance) {
  DetRng rng(77);
  int cases = 0;
  for (int trial = 0; trial < 40; ++trial) {
    for (const ConvCode& c : test_codes(trial % 2 == 0)) {
      const std::size_t k = 1 + trial % 9;
      Bits r = conv_encode(c, random_bits(rng, k));
      for (auto& x : r) x ^= static_cast<std::uint8_t>(rng.below(5) == 0);  // 20 % bit errors
      std::size_t best = r.size() + 1;
      for (std::uint32_t v = 0; v < (1u << k); ++v) {
        Bits m(k);
        for (std::size_t i = 0; i < k; ++i) m[i] = (v >> i) & 1u;
        best = std::min(best, hamming(conv_encode(c, m), r));
      }
      // Ties are common with hard bits, so compare distances, not messages.
      ASSERT_EQ(hamming(conv_encode(c, viterbi_decode_hard(c, r, k)), r), best);
      ++cases;
    }
  }
  EXPECT_EQ(cases, 160);
}

namespace {

struct BerCount {
  std::size_t soft = 0, hard = 0, uncoded = 0, bits = 0;
};

// BPSK over AWGN at the given Eb/N0 (dB): code bits ±1 plus N(0, sigma^2) with
// sigma^2 = 1 / (2 R Eb/N0), R = k / coded length (the tail's rate loss is charged).
// The uncoded reference sends the message bits themselves (R = 1) through the same channel.
BerCount simulate(const ConvCode& c, double ebn0_db, std::size_t k, std::size_t blocks,
                  std::uint64_t seed) {
  DetRng rng(seed);
  const double ebn0 = std::pow(10.0, ebn0_db / 10.0);
  BerCount n;
  for (std::size_t b = 0; b < blocks; ++b) {
    const Bits m = random_bits(rng, k);
    const Bits code = conv_encode(c, m);
    const double sigma = std::sqrt(code.size() / (2.0 * k * ebn0));
    std::vector<double> soft(code.size());
    Bits hard(code.size());
    for (std::size_t j = 0; j < code.size(); ++j) {
      soft[j] = (code[j] ? 1.0 : -1.0) + sigma * rng.normal();
      hard[j] = soft[j] > 0.0;
    }
    n.soft += hamming(viterbi_decode(c, soft, k), m);
    n.hard += hamming(viterbi_decode_hard(c, hard, k), m);
    const double sigma_u = std::sqrt(1.0 / (2.0 * ebn0));
    for (std::size_t i = 0; i < k; ++i) {
      const double y = (m[i] ? 1.0 : -1.0) + sigma_u * rng.normal();
      n.uncoded += (y > 0.0) != (m[i] == 1);
    }
    n.bits += k;
  }
  return n;
}

}  // namespace

TEST(ConvCode, SoftBeatsHardBeatsUncodedAt5dB) {
  // At Eb/N0 = 5 dB: uncoded BER = Q(sqrt(2*3.16)) = 5.9e-3. Measured with these seeds:
  // K=3 (7,5): soft 1, hard 38, uncoded 91 of 16384; K=7 (171,133): soft 0, hard 36, uncoded 90.
  // (At 3 dB hard decisions lose to uncoded bits — about 2 dB of soft information is thrown away;
  // see SoftDecodingGainAt3dB.)
  for (const ConvCode& c : {default_code(2), code_of(7, {0171, 0133}, true)}) {
    const BerCount n = simulate(c, 5.0, 64, 256, 1005);
    SCOPED_TRACE("K=" + std::to_string(c.constraint_length) + " soft " + std::to_string(n.soft) +
                 " hard " + std::to_string(n.hard) + " uncoded " + std::to_string(n.uncoded));
    EXPECT_EQ(n.bits, 16384u);
    const double expected_uncoded = q_function(std::sqrt(2.0 * std::pow(10.0, 0.5))) * n.bits;
    EXPECT_NEAR(static_cast<double>(n.uncoded), expected_uncoded, 0.3 * expected_uncoded);
    EXPECT_LT(n.hard, n.uncoded * 0.6);
    EXPECT_LE(n.soft * 10, n.hard);
    EXPECT_GE(n.hard, 10u);  // enough errors for the comparison to mean something
  }
}

TEST(ConvCode, SoftDecodingGainAt3dB) {
  // At 3 dB: uncoded BER = Q(2) = 2.3e-2. Soft (7,5) decoding stays far below it, while hard
  // decisions do not reach it at this SNR. Measured: soft 12, hard 100, uncoded 55 of 2560.
  const BerCount n = simulate(default_code(2), 3.0, 64, 40, 1);
  SCOPED_TRACE("soft " + std::to_string(n.soft) + " hard " + std::to_string(n.hard) + " uncoded " +
               std::to_string(n.uncoded));
  EXPECT_EQ(n.bits, 2560u);
  const double expected_uncoded = q_function(2.0 * std::sqrt(std::pow(10.0, 0.3) / 2.0)) * n.bits;
  EXPECT_NEAR(static_cast<double>(n.uncoded), expected_uncoded, 0.35 * expected_uncoded);
  EXPECT_LT(n.soft * 2, n.uncoded);
  EXPECT_LT(n.soft * 4, n.hard);
  EXPECT_GE(n.soft, 1u);  // not a trivially clean channel
}

// ---------------------------------------------------------------- joint decoding

namespace {

std::vector<double> noisy(const Bits& code, double sigma, DetRng& rng) {
  std::vector<double> s = to_pm1(code);
  for (double& v : s) v += sigma * rng.normal();
  return s;
}

}  // namespace

TEST(JointViterbi, OneWordDecodesAsViterbi) {
  DetRng rng(31);
  for (bool terminate : {true, false})
    for (const ConvCode& c : test_codes(terminate))
      for (int trial = 0; trial < 20; ++trial) {
        const Bits m = random_bits(rng, 24);
        const std::vector<double> soft = noisy(conv_encode(c, m), 1.2, rng);
        EXPECT_EQ(viterbi_decode_joint({{&c, &soft, 0.7}}, m.size()), viterbi_decode(c, soft, 24));
      }
}

TEST(JointViterbi, EqualsBruteForceMaximumLikelihood) {
  // Two convolutional words of one K (rates 1/2 and 1/3) and an uncoded repetition word, at
  // unequal weights: the decoder's message maximises the weighted sum of correlations over all
  // 2^k messages.
  const ConvCode a = default_code(2), b = default_code(3);
  DetRng rng(99);
  const std::size_t k = 8;
  for (int trial = 0; trial < 30; ++trial) {
    const Bits m = random_bits(rng, k);
    const std::vector<double> sa = noisy(conv_encode(a, m), 1.5, rng),
                              sb = noisy(conv_encode(b, m), 1.5, rng),
                              sr = noisy(repetition_encode(m, 2 * k), 1.5, rng);
    const double wa = 0.8, wb = 0.35, wr = 0.5;
    const Bits got = viterbi_decode_joint({{&a, &sa, wa}, {&b, &sb, wb}, {nullptr, &sr, wr}}, k);
    double best = -std::numeric_limits<double>::infinity();
    for (std::uint32_t x = 0; x < (1u << k); ++x) {
      Bits c(k);
      for (std::size_t i = 0; i < k; ++i) c[i] = static_cast<std::uint8_t>((x >> i) & 1u);
      best = std::max(best, wa * correlation(sa, conv_encode(a, c)) +
                                wb * correlation(sb, conv_encode(b, c)) +
                                wr * correlation(sr, repetition_encode(c, 2 * k)));
    }
    const double mine = wa * correlation(sa, conv_encode(a, got)) +
                        wb * correlation(sb, conv_encode(b, got)) +
                        wr * correlation(sr, repetition_encode(got, 2 * k));
    EXPECT_NEAR(mine, best, 1e-9 * (1 + std::abs(best)));
  }
}

TEST(JointViterbi, TwoHalfEnergyWordsDecodeBetterTogether) {
  // One message in a rate-1/2 and a rate-1/3 word at equal noise: each alone has the energy of
  // its own word only; together (maximum-ratio weights, equal here) they have both. Measured
  // with this seed: bit errors alone 516 (1/2) and 135 (1/3), together 6, of 6400.
  const ConvCode a = default_code(2), b = default_code(3);
  DetRng rng(4242);
  std::size_t ea = 0, eb = 0, ej = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const Bits m = random_bits(rng, 32);
    const std::vector<double> sa = noisy(conv_encode(a, m), 0.9, rng),
                              sb = noisy(conv_encode(b, m), 0.9, rng);
    ea += hamming(viterbi_decode(a, sa, 32), m);
    eb += hamming(viterbi_decode(b, sb, 32), m);
    ej += hamming(viterbi_decode_joint({{&a, &sa, 1.0}, {&b, &sb, 1.0}}, 32), m);
  }
  SCOPED_TRACE("alone " + std::to_string(ea) + " / " + std::to_string(eb) + ", together " +
               std::to_string(ej));
  EXPECT_GE(eb, 20u);  // a channel noisy enough for the comparison to mean something
  EXPECT_LT(ej * 4, eb);
  EXPECT_LT(ej * 4, ea);
}

TEST(JointViterbi, RejectsWordsThatShareNoTrellis) {
  const ConvCode a = default_code(2), k7 = code_of(7, {0171, 0133}, true);
  const std::vector<double> sa(coded_length(a, 8), 0.5), s7(coded_length(k7, 8), 0.5);
  EXPECT_THROW(viterbi_decode_joint({{&a, &sa, 1}, {&k7, &s7, 1}}, 8), UsageError);
  EXPECT_THROW(viterbi_decode_joint({}, 8), UsageError);
  const std::vector<double> short_word(5, 1.0);
  EXPECT_THROW(viterbi_decode_joint({{&a, &short_word, 1}}, 8), UsageError);
  const std::vector<double> bad{std::nan("")};
  EXPECT_THROW(viterbi_decode_joint({{nullptr, &bad, 1}}, 1), UsageError);
}

// ---------------------------------------------------------------- repetition code

TEST(Repetition, EncodeIsCyclic) {
  EXPECT_EQ(str_of(repetition_encode(bits_of("101"), 8)), "10110110");
  EXPECT_EQ(str_of(repetition_encode(bits_of("10"), 2)), "10");
  EXPECT_THROW(repetition_encode(bits_of("101"), 2), CapacityError);
  EXPECT_THROW(repetition_encode(Bits{}, 5), UsageError);
  EXPECT_THROW(repetition_encode(Bits{1, 3}, 5), UsageError);
}

TEST(Repetition, RoundTripWithoutNoise) {
  DetRng rng(3);
  for (std::size_t k = 1; k <= 64; ++k) {
    const Bits m = random_bits(rng, k);
    const std::size_t reps_plus = k * 3 + k / 2;  // not a multiple of k
    EXPECT_EQ(repetition_decode(to_pm1(repetition_encode(m, reps_plus)), k), m) << "k=" << k;
    EXPECT_EQ(repetition_decode(to_pm1(repetition_encode(m, k)), k), m) << "k=" << k;
  }
}

TEST(Repetition, MajorityWithErrors) {
  // 5 copies of 16 bits: flipping 2 copies of every bit still decodes; flipping 3 does not.
  DetRng rng(4);
  const Bits m = random_bits(rng, 16);
  std::vector<double> s = to_pm1(repetition_encode(m, 80));
  for (std::size_t i = 0; i < 16; ++i) {
    s[i] = -s[i];
    s[16 + i] = -s[16 + i];
  }
  EXPECT_EQ(repetition_decode(s, 16), m);
  for (std::size_t i = 0; i < 16; ++i) s[32 + i] = -s[32 + i];
  Bits flipped = m;
  for (auto& x : flipped) x ^= 1;
  EXPECT_EQ(repetition_decode(s, 16), flipped);
}

TEST(Repetition, SoftSumWeighsConfidence) {
  // One confident +2.5 outweighs two weak -1.0 (sum +0.5 -> 1); the opposite sum -0.5 -> 0.
  EXPECT_EQ(repetition_decode({2.5, -1.0, -1.0}, 1), Bits{1});
  EXPECT_EQ(repetition_decode({1.5, -1.0, -1.0}, 1), Bits{0});
  // Ties and erasures give 0.
  EXPECT_EQ(repetition_decode({1.0, -1.0, -1.0, 1.0}, 2), (Bits{0, 0}));  // both sums are 0
  EXPECT_EQ(repetition_decode({0.0, 0.0, 0.0, 0.25}, 2), (Bits{0, 1}));
  EXPECT_THROW(repetition_decode({1.0}, 2), CapacityError);
  EXPECT_THROW(repetition_decode({1.0}, 0), UsageError);
  EXPECT_THROW(repetition_decode({std::nan("")}, 1), UsageError);
}

// ---------------------------------------------------------------- interleavers

namespace {
const Bytes kKey = {'c', 'a', 'g', 'e', 'm', 'a', 'r', 'k', '-',
                    't', 'e', 's', 't', '-', 'k', 'e', 'y'};
}

TEST(Interleaver, IsAValidPermutation) {
  for (std::size_t m : {0u, 1u, 2u, 7u, 96u, 1000u}) {
    const Interleaver il = make_interleaver(kKey, "I1", m);
    ASSERT_EQ(il.perm.size(), m);
    std::vector<int> seen(m, 0);
    for (std::uint32_t p : il.perm) {
      ASSERT_LT(p, m);
      ++seen[p];
    }
    for (int s : seen) ASSERT_EQ(s, 1);
    EXPECT_NO_THROW(check_interleaver(il, m, "test"));
  }
}

TEST(Interleaver, DeinterleaveInvertsInterleave) {
  DetRng rng(9);
  const Interleaver il = make_interleaver(kKey, "I2", 102);
  std::vector<double> x(102);
  for (double& v : x) v = rng.normal();
  const std::vector<double> y = interleave(il, x);
  for (std::size_t i = 0; i < x.size(); ++i)
    ASSERT_EQ(y[i], x[il.perm[i]]);  // out[i] = in[perm[i]]
  EXPECT_EQ(deinterleave(il, y), x);
  EXPECT_EQ(interleave(il, deinterleave(il, x)), x);
  const Bits b = random_bits(rng, 102);
  EXPECT_EQ(deinterleave(il, interleave(il, b)), b);
}

TEST(Interleaver, KeyAndLabelSelectThePermutation) {
  const Bytes other_key = {'c', 'a', 'g', 'e', 'm', 'a', 'r', 'k', '-',
                           't', 'e', 's', 't', '-', 'k', 'e', 'z'};
  const auto a = make_interleaver(kKey, "I1", 96).perm;
  EXPECT_EQ(make_interleaver(kKey, "I1", 96).perm, a);
  const auto b = make_interleaver(kKey, "I2", 96).perm;
  const auto c = make_interleaver(other_key, "I1", 96).perm;
  // Distinct permutations should differ almost everywhere (a random pair agrees on ~1 of 96).
  std::size_t same_ab = 0, same_ac = 0;
  for (std::size_t i = 0; i < 96; ++i) {
    same_ab += a[i] == b[i];
    same_ac += a[i] == c[i];
  }
  EXPECT_LT(same_ab, 10u);
  EXPECT_LT(same_ac, 10u);
}

TEST(Interleaver, GoldenPermutation) {
  // Computed independently (Python hmac/hashlib) from the definition in src/core/prf.h:
  // HMAC-SHA256(key, label || 0x00 || be64(counter)), little-endian u64 draws, rejection
  // sampling, Fisher–Yates from the top. A change of PRF or shuffle breaks this.
  EXPECT_EQ(make_interleaver(kKey, "I1", 12).perm,
            (std::vector<std::uint32_t>{11, 3, 7, 0, 6, 9, 5, 1, 10, 8, 4, 2}));
  EXPECT_EQ(make_interleaver(kKey, "I2", 12).perm,
            (std::vector<std::uint32_t>{9, 4, 11, 6, 7, 3, 1, 8, 5, 0, 10, 2}));
}

TEST(Interleaver, RejectsMismatchedOrBrokenPermutations) {
  const Interleaver il = make_interleaver(kKey, "I1", 8);
  EXPECT_THROW(interleave(il, std::vector<double>(7, 0.0)), UsageError);
  EXPECT_THROW(deinterleave(il, Bits(9, 0)), UsageError);
  EXPECT_THROW(interleave(Interleaver{{0, 1, 1}}, Bits{1, 0, 1}), UsageError);    // repeat
  EXPECT_THROW(deinterleave(Interleaver{{0, 3, 1}}, Bits{1, 0, 1}), UsageError);  // out of range
}

// ---------------------------------------------------------------- the paper's chain (Eq. 15-19)

TEST(EccChain, ThreeInterleavedCopiesAveragedThenSoftDecoded) {
  // A = 32 bits -> B (rate 1/3, 102 bits) -> B^x = I_x(B) -> ±1 + noise -> I_x^{-1} -> mean ->
  // Viterbi.
  const ConvCode c = default_code(3);
  DetRng rng(31);
  const Bits a = random_bits(rng, 32);
  const Bits b = conv_encode(c, a);
  const char* labels[3] = {"I1", "I2", "I3"};
  std::vector<double> mean(b.size(), 0.0);
  for (const char* label : labels) {
    const Interleaver il = make_interleaver(kKey, label, b.size());
    std::vector<double> bx = to_pm1(interleave(il, b));
    for (double& v : bx) v += 1.5 * rng.normal();  // each copy alone is very noisy
    const std::vector<double> back = deinterleave(il, bx);
    for (std::size_t j = 0; j < b.size(); ++j) mean[j] += back[j] / 3.0;
  }
  // With this seed 12 of the 102 averaged values still have the wrong sign; the code fixes them.
  std::size_t sign_errors = 0;
  for (std::size_t j = 0; j < b.size(); ++j) sign_errors += (mean[j] > 0.0) != (b[j] == 1);
  EXPECT_GE(sign_errors, 5u);
  EXPECT_EQ(viterbi_decode(c, mean, 32), a);
}
