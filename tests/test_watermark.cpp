#include <gtest/gtest.h>

#include <cmath>

#include "attacks/attacks.h"
#include "core/error.h"
#include "registration/transform.h"
#include "watermark/codec.h"
#include "watermark/detection.h"
#include "watermark/mark.h"
#include "watermark/plan.h"

using namespace cagemark;

namespace {

/// A closed torus grid cage of nu × nv quads (nu*nv vertices), with a bump to break symmetry.
Cage torus(int nu, int nv) {
  Cage c;
  c.name = "torus";
  c.topology.num_vertices = static_cast<std::size_t>(nu * nv);
  c.positions.resize(nu * nv, 3);
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      double u = 2 * M_PI * i / nu, v = 2 * M_PI * j / nv;
      double r = 0.35 * (1 + 0.2 * std::cos(3 * u) * std::sin(v));
      c.positions.row(i * nv + j) << (1 + r * std::cos(v)) * std::cos(u),
          (1 + r * std::cos(v)) * std::sin(u), r * std::sin(v) + 0.1 * std::cos(u);
    }
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      c.topology.face_sizes.push_back(4);
      for (auto [a, b] : {std::pair{i, j}, {i + 1, j}, {i + 1, j + 1}, {i, j + 1}})
        c.topology.face_vertices.push_back(static_cast<std::uint32_t>((a % nu) * nv + (b % nv)));
    }
  return c;
}

Bits random_bits(DetRng& r, std::size_t k) {
  Bits b(k);
  for (auto& x : b) x = static_cast<std::uint8_t>(r.next_u64() & 1);
  return b;
}

const Bytes kKey = {'t', 'e', 's', 't', '-', 'k', 'e', 'y', '-', '0', '1', '2', '3', '4', '5', '6'};

}  // namespace

TEST(Detection, FalseAlarmProbability) {
  EXPECT_DOUBLE_EQ(false_alarm_probability(32, 32), std::ldexp(1.0, -32));
  EXPECT_NEAR(false_alarm_probability(30, 32), 529.0 / 4294967296.0, 1e-18);
  EXPECT_NEAR(false_alarm_probability(16, 32), 0.5 + 601080390.0 / 8589934592.0,
              1e-12);  // 1/2 + C(32,16)/2^33
  EXPECT_DOUBLE_EQ(false_alarm_probability(0, 32), 1.0);
  EXPECT_DOUBLE_EQ(correlation_percent(32, 32), 100.0);
  EXPECT_DOUBLE_EQ(correlation_percent(16, 32), 0.0);
  EXPECT_DOUBLE_EQ(correlation_percent(24, 32), 50.0);
  EXPECT_NEAR(false_alarm_probability_corrected(1e-6, 1000), 1 - std::pow(1 - 1e-6, 1000), 1e-12);
}

TEST(Plan, LffBetaFollowsEquation10) {
  // s_i = 10 - i: the least-squares gradient is exactly -1, so beta_i = -i + 1 + T for i < T.
  Eigen::VectorXd s(20);
  for (int i = 0; i < 20; ++i) s(i) = 10.0 - (i + 1);
  double g = 0;
  auto beta = lff_beta(s, 5, 20, &g);
  EXPECT_NEAR(g, -1.0, 1e-12);
  EXPECT_NEAR(beta[0], 5.0, 1e-12);  // i = 1
  EXPECT_NEAR(beta[3], 2.0, 1e-12);  // i = 4
  EXPECT_NEAR(beta[4], 1.0, 1e-12);  // i = 5 = T
  EXPECT_NEAR(beta[19], 1.0, 1e-12);
  // A rising spectrum never weakens low frequencies below the simple scheme; a steep one is capped.
  for (int i = 0; i < 20; ++i) s(i) = 100.0 * (i + 1);
  beta = lff_beta(s, 10, 20, &g);
  EXPECT_GT(g, 0);
  EXPECT_DOUBLE_EQ(beta[0], 1.0);
  for (int i = 0; i < 20; ++i) s(i) = 1000.0 - 100.0 * (i + 1);
  beta = lff_beta(s, 10, 20, &g);
  EXPECT_DOUBLE_EQ(beta[0], 10.0);
}

TEST(Plan, CapacityMessageNamesWhatIsNeeded) {
  WatermarkOptions o;
  o.rate_inverse = 2;
  try {
    resolve_code(o, 8, 1, 7, true);
    FAIL() << "expected CapacityError";
  } catch (const CapacityError& e) {
    EXPECT_STREQ(
        e.what(),
        "cage has 8 vertices; a 32-bit mark at rate 1/2 needs at least 69 (or fewer --bits)");
  }
  // Auto rate: 1/3 when (32+2)*3 = 102 coefficients fit, else 1/2.
  o.rate_inverse = 0;
  EXPECT_EQ(resolve_code(o, 103, 1, 102, true).rate_inverse(), 3);
  EXPECT_EQ(resolve_code(o, 102, 1, 101, true).rate_inverse(), 2);
  // Spreading: a dense basis uses every coefficient, the paper's scheme only the code length.
  Plan p = resolve_code(o, 300, 1, 299, true);
  EXPECT_EQ(p.code_length, 102u);
  EXPECT_EQ(p.used(), 299u);
  EXPECT_EQ(p.copies(), 3u);
  o.set_paper();
  EXPECT_EQ(resolve_code(o, 300, 1, 299, true).used(), 102u);
  o.constraint_length = 7;  // K = 7 without generators: the standard (133,171,165) code
  EXPECT_EQ(resolve_code(o, 300, 1, 299, true).code_length, (32u + 6u) * 3u);
}

TEST(Watermark, ZeroStrengthIsIdentity) {
  Cage c = torus(16, 10);
  WatermarkOptions o;
  o.alpha = 0;
  Prepared p = prepare_cage(c, o);
  DetRng r(3);
  Positions m = embed_positions(c, p, random_bits(r, 32), kKey);
  EXPECT_LT((m - c.positions).cwiseAbs().maxCoeff(), 1e-13);
}

TEST(Watermark, RoundTripAllVariants) {
  Cage c = torus(16, 10);  // 160 vertices
  DetRng r(11);
  for (Modulation mod : {Modulation::LFF, Modulation::Simple})
    for (CodeKind code : {CodeKind::Convolutional, CodeKind::Repetition})
      for (int rate : {2, 3})
        for (bool paper : {true, false}) {
          WatermarkOptions o;
          o.modulation = mod;
          o.code = code;
          o.rate_inverse = rate;
          o.layout = LayoutChoice::Spectral;  // the coefficients checked below (the torus is
                                              // 16-fold symmetric: auto would use its carriers)
          if (paper) o.set_paper();
          Prepared p = prepare_cage(c, o);
          Bits msg = random_bits(r, 32);
          Positions m = embed_positions(c, p, msg, kKey);
          Extraction e = extract(p.plan, p.analysis, m, kKey, msg);
          EXPECT_EQ(e.bits_matched, 32u)
              << modulation_name(mod) << " " << code_name(code) << " 1/" << rate;
          EXPECT_NEAR(e.mark_strength, 1.0, 1e-9);
          EXPECT_TRUE(e.false_alarm_probability < 1e-9);
          // The modulated coefficients moved by exactly +-alpha*beta (Eq. 17).
          Eigen::MatrixXd c1 =
              coefficients(p.analysis.basis, normalise(m, p.analysis.normalisation));
          Eigen::MatrixXd d = c1 - p.analysis.coefficients;
          for (std::size_t j = 0; j < p.plan.used(); ++j)
            EXPECT_NEAR(std::abs(d(static_cast<Eigen::Index>(p.plan.first_column + j), 0)),
                        p.plan.alpha * p.plan.beta[j], 1e-12);
          EXPECT_NEAR(d.row(0).norm(), 0.0, 1e-12);  // DC never modulated
        }
}

TEST(Watermark, UnmarkedAndWrongKeyAreNotDetected) {
  Cage c = torus(16, 10);
  Prepared p = prepare_cage(c, WatermarkOptions{});
  DetRng r(5);
  Bits msg = random_bits(r, 32);
  Extraction clean = extract(p.plan, p.analysis, c.positions, kKey, msg);
  EXPECT_TRUE(clean.no_signal);
  EXPECT_DOUBLE_EQ(clean.false_alarm_probability, 1.0);
  // A lightly noised unmarked copy: random bits, probability well above 1e-3.
  Extraction noisy = extract(p.plan, p.analysis, noise_symmetric(c.positions, 0.002, r), kKey, msg);
  EXPECT_GT(noisy.false_alarm_probability, 1e-3);
  EXPECT_LT(std::abs(noisy.mark_strength), 0.35);
  // Wrong keys: over 60 keys the decoded bits are fair coins (mean correlation ~0, none detected).
  Positions m = embed_positions(c, p, msg, kKey);
  double mean = 0;
  int detected = 0;
  for (int i = 0; i < 60; ++i) {
    Bytes other = r.bytes(16);
    Extraction e = extract(p.plan, p.analysis, m, other, msg);
    mean += e.correlation / 60;
    detected += e.false_alarm_probability < 1e-6;
  }
  EXPECT_EQ(detected, 0);
  EXPECT_LT(std::abs(mean), 12.0);  // 3 sigma of the mean of 60 draws (sigma 100/sqrt(32*60))
}

// The blind judge of synchronisation (decoding_confidence): ~1 for an intact mark, what the
// decoder finds in noise for none (an unmarked noised copy, the mark read with wrong keys).
TEST(Watermark, DecodingConfidenceTellsAMarkFromNoise) {
  Cage c = torus(16, 10);
  WatermarkOptions spectral;
  spectral.layout = LayoutChoice::Spectral;  // one code word's confidence (the torus is symmetric)
  Prepared p = prepare_cage(c, spectral);
  DetRng r(11);
  const Bits msg = random_bits(r, 32);
  const Positions m = embed_positions(c, p, msg, kKey);
  const Bits any(32, 0);  // the confidence does not read the expected message
  EXPECT_GT(decoding_confidence(p.plan, extract(p.plan, p.analysis, m, kKey, any), kKey), 0.95);
  EXPECT_GT(decoding_confidence(
                p.plan, extract(p.plan, p.analysis, noise_paper(m, 0.01, r), kKey, any), kKey),
            0.8);
  double worst = 0;
  for (int i = 0; i < 20; ++i) {
    const Bytes other = r.bytes(16);
    worst = std::max(
        worst, decoding_confidence(p.plan, extract(p.plan, p.analysis, m, other, any), other));
    worst = std::max(
        worst,
        decoding_confidence(
            p.plan, extract(p.plan, p.analysis, noise_symmetric(c.positions, 0.002, r), kKey, any),
            kKey));
  }
  std::printf("confidence of no mark, worst of 40: %.3f\n", worst);
  EXPECT_LT(worst, 0.7);
  // No signal at all (the original itself): 0.
  EXPECT_EQ(decoding_confidence(p.plan, extract(p.plan, p.analysis, c.positions, kKey, any), kKey),
            0.0);
}

TEST(Watermark, SurvivesPaperAttacks) {
  Cage c = torus(20, 12);  // 240 vertices
  Prepared p = prepare_cage(c, WatermarkOptions{});
  DetRng r(9);
  double sum_noise = 0, sum_scale = 0, sum_quant = 0;
  const int trials = 10;
  for (int t = 0; t < trials; ++t) {
    Bits msg = random_bits(r, 32);
    Positions m = embed_positions(c, p, msg, kKey);
    sum_noise += extract(p.plan, p.analysis, noise_paper(m, 0.02, r), kKey, msg).correlation;
    Positions scaled = scale_axes(m, 0.3, r);
    sum_scale +=
        extract(p.plan, p.analysis, fit_affine(scaled, c.positions).apply(scaled), kKey, msg)
            .correlation;
    sum_quant += extract(p.plan, p.analysis, quantize(m, 6), kKey, msg).correlation;
  }
  EXPECT_GE(sum_noise / trials, 99.0);
  EXPECT_GE(sum_scale / trials, 99.0);
  EXPECT_GE(sum_quant / trials, 99.0);
}

// A non-manifold cage (the torus with fins: two extra quads on one edge, a triangle on another)
// carries its mark on its manifold split; the file's positions (copies merged by their mean)
// decode whole, an unmarked copy shows no signal, and the salt is the input's digest.
TEST(Watermark, NonManifoldCageIsMarkedOnItsSplitAndSaltedByTheInput) {
  Cage c = torus(16, 10);
  const std::uint32_t n = 160;
  c.topology.num_vertices = n + 3;
  c.positions.conservativeResize(n + 3, 3);
  c.positions.row(n) << 1.6, 0.0, 0.3;
  c.positions.row(n + 1) << 1.6, 0.2, 0.3;
  c.positions.row(n + 2) << 0.0, 1.7, 0.0;
  for (std::uint32_t v : {0u, 1u, n + 1, n}) c.topology.face_vertices.push_back(v);  // edge {0,1}
  for (std::uint32_t v : {1u, 0u, n, n + 1}) c.topology.face_vertices.push_back(v);
  for (std::uint32_t v : {40u, 41u, n + 2}) c.topology.face_vertices.push_back(v);  // edge {40,41}
  c.topology.face_sizes.insert(c.topology.face_sizes.end(), {4, 4, 3});
  ASSERT_NE(manifold_problem(c.topology), "");
  const Prepared p = prepare_cage(c, WatermarkOptions{});
  ASSERT_NE(p.analysis.split, nullptr);
  EXPECT_EQ(p.analysis.split->non_manifold_edges, 2u);
  EXPECT_EQ(static_cast<std::size_t>(p.analysis.basis.vectors.rows()),
            p.analysis.split->topology.num_vertices);
  EXPECT_EQ(p.plan.salt, cage_salt(c));
  EXPECT_NE(p.plan.salt, cage_salt(split_cage(c, *p.analysis.split)));
  DetRng r(5);
  const Bits msg = random_bits(r, 32);
  const Positions m = embed_positions(c, p, msg, kKey);
  ASSERT_EQ(m.rows(), c.positions.rows());
  const Extraction e = extract(p.plan, p.analysis, m, kKey, msg);
  EXPECT_EQ(e.bits_matched, 32u);
  EXPECT_GT(e.mark_strength, 0.8);
  EXPECT_LT(e.false_alarm_probability, 1e-9);
  const Extraction none = extract(p.plan, p.analysis, c.positions, kKey, msg);
  EXPECT_TRUE(none.no_signal);
  EXPECT_EQ(none.false_alarm_probability, 1.0);
  // A record's plan re-analysed from the same non-manifold original decodes the same.
  Plan again = p.plan;
  const CageAnalysis a = analyse_for_plan(c, again);
  EXPECT_EQ(extract(again, a, m, kKey, msg).bits_matched, 32u);
}
