// Symmetry groups of cages, the symmetrisation attack, and the symmetry-aware (invariant) layout.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>

#include "attacks/attacks.h"
#include "core/error.h"
#include "formats/cage_io.h"
#include "mesh/mesh.h"
#include "registration/point_index.h"
#include "symmetry/group.h"
#include "symmetry/invariant.h"
#include "test_env.h"
#include "watermark/mark.h"

using namespace cagemark;

namespace {

Cage load(const std::string& rel) {
  Cage c = read_cage(test::data_path(rel)).cage;
  resolve_default_scheme(c);
  return c;
}

Bits message(std::uint64_t seed, std::size_t k = 32) {
  DetRng r(seed);
  Bits b(k);
  for (auto& v : b) v = static_cast<std::uint8_t>(r.next_u64() & 1);
  return b;
}

Bytes key_of(std::uint64_t seed) {
  DetRng r(seed);
  return r.bytes(32);
}

double rms_displacement(const Positions& a, const Positions& b) {
  return std::sqrt((a - b).rowwise().squaredNorm().mean()) / bounding_box(a).largest_side();
}

WatermarkOptions layout_options(LayoutChoice l) {
  WatermarkOptions o;
  o.layout = l;
  return o;
}

/// The symmetrisation attacker, written apart from the library: the axis of a surface of
/// revolution from the principal axes (the one whose inertia differs from the other two), then
/// the turn by 2π/N about it with each vertex sent to its nearest vertex; the cage is replaced by
/// the average over the N turns (each pulled back by its inverse rotation).
Positions independent_symmetrise(const Positions& x, int N) {
  const Eigen::RowVector3d c = x.colwise().mean();
  const Positions y = x.rowwise() - c;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(y.transpose() * y);
  const Eigen::Vector3d l = es.eigenvalues();
  // The distinct eigenvalue: the one farthest from the mean of the other two.
  int axis = 0;
  double far = -1;
  for (int i = 0; i < 3; ++i) {
    const double others = (l.sum() - l[i]) / 2, d = std::abs(l[i] - others);
    if (d > far) far = d, axis = i;
  }
  const Eigen::Vector3d a = es.eigenvectors().col(axis).normalized();
  const PointIndex index(y);
  Positions sum = Positions::Zero(x.rows(), 3);
  for (int k = 0; k < N; ++k) {
    const Eigen::Matrix3d R = Eigen::AngleAxisd(2 * M_PI * k / N, a).toRotationMatrix();
    for (Eigen::Index i = 0; i < y.rows(); ++i) {
      const auto nb = index.nearest(R * y.row(i).transpose());
      sum.row(i) += (R.transpose() * y.row(nb.index).transpose()).transpose();
    }
  }
  Positions out = sum / N;
  return out.rowwise() + c;
}

}  // namespace

TEST(SymmetryGroup, SurfacesOfRevolutionHaveDihedralGroups) {
  CAGEMARK_REQUIRE_DATA("opensubdiv/catmark_pawn.obj");
  struct Case {
    const char* file;
    std::size_t fold;
  };
  for (const Case& k :
       {Case{"opensubdiv/catmark_pawn.obj", 24}, Case{"opensubdiv/catmark_rook.obj", 8}}) {
    const Cage c = load(k.file);
    const SymmetryGroup g = find_symmetry_group(c.topology, c.positions);
    const GroupSummary s = summarise(g);
    EXPECT_EQ(s.fold, k.fold) << k.file;
    EXPECT_EQ(s.order, 2 * k.fold) << k.file << ": " << s.text;  // N rotations and N mirror planes
    EXPECT_EQ(s.reflections, k.fold) << k.file;
    EXPECT_LT(s.worst_rms, 1e-3) << k.file;
    // The original is its own average, up to its own asymmetry (the pawn's pole vertex is off
    // the axis by 0.3 % of the side).
    EXPECT_LT(rms_displacement(c.positions, symmetrise(c.positions, g)), 1e-3) << k.file;
  }
}

TEST(SymmetryGroup, AsymmetricCageHasOnlyTheIdentity) {
  CAGEMARK_REQUIRE_DATA("libigl-tutorial-data/decimated-knight.off");
  const Cage c = load("libigl-tutorial-data/decimated-knight.off");
  const SymmetryGroup g = find_symmetry_group(c.topology, c.positions);
  EXPECT_EQ(g.order(), 1u) << summarise(g).text;
}

TEST(SymmetryGroup, SymmetriseIsAProjection) {
  const Cage c = load("opensubdiv/catmark_rook.obj");
  const SymmetryGroup g = find_symmetry_group(c.topology, c.positions);
  DetRng rng(5);
  const Positions noisy = noise_symmetric(c.positions, 0.002, rng);
  const Positions once = symmetrise(noisy, g), twice = symmetrise(once, g);
  EXPECT_LT(rms_displacement(once, twice), 1e-9);
  EXPECT_GT(rms_displacement(noisy, once), 5e-4);  // most of the noise is not invariant
}

TEST(InvariantCarriers, AreInvariantOrthonormalAndFreeOfSimilarityMotions) {
  const Cage c = load("opensubdiv/catmark_rook.obj");
  const SymmetryGroup g = find_symmetry_group(c.topology, c.positions);
  const double tol = SpectralOptions{}.cluster_tolerance;
  const InvariantCarriers all = invariant_carriers(c.topology, c.positions, g, 100000, tol, false);
  // About 2 of every vertex's 3 coordinates per 16 group elements (radial and axial patterns
  // survive the 8 turns; the mirror planes remove the tangential one), all of them carriers.
  const std::size_t n = c.num_vertices();
  EXPECT_EQ(all.size(), all.invariant_dimension);
  EXPECT_GT(all.size(), 3 * n / 16 / 2);
  EXPECT_LT(all.size(), 3 * n / 16 * 2);
  const InvariantCarriers low = invariant_carriers(c.topology, c.positions, g, 40, tol, false);
  ASSERT_GE(low.size(), 40u);
  EXPECT_LT(low.size(), 48u);  // 40, extended to the end of a cluster at most
  EXPECT_LT(low.top_eigenvalue, all.top_eigenvalue);
  const Eigen::Vector3d centre = c.positions.colwise().mean().transpose();
  Positions scale = c.positions.rowwise() - centre.transpose();
  scale /= scale.norm();
  std::vector<double> amp(low.size(), 0.0);
  for (std::size_t j = 0; j < low.size(); j += 3) {
    std::fill(amp.begin(), amp.end(), 0.0);
    amp[j] = 1.0;
    const Positions d = carrier_delta(low, amp);
    EXPECT_NEAR(d.squaredNorm(), 1.0, 1e-9);  // unit norm (orthonormal basis columns)
    // A displacement along a carrier is unchanged by the group average
    // (to the group's own closure error: each R is fitted to its map, so R_gh ≈ R_g R_h) ...
    EXPECT_LT((average_displacement(d, g) - d).norm(), 1e-5) << "carrier " << j;
    // ... and is no similarity motion: no uniform scale, no translation.
    EXPECT_LT(std::abs((d.array() * scale.array()).sum()), 1e-9) << "carrier " << j;
    EXPECT_LT(d.colwise().sum().norm(), 1e-9) << "carrier " << j;
  }
}

TEST(InvariantLayout, MarkSurvivesSymmetrisationWhereTheSpectralOneDoesNot) {
  for (const char* file : {"opensubdiv/catmark_pawn.obj", "opensubdiv/catmark_rook.obj"}) {
    const Cage c = load(file);
    const Bits msg = message(11);
    const Bytes key = key_of(12);
    const Prepared inv = prepare_cage(c, layout_options(LayoutChoice::Invariant));
    const Prepared spec = prepare_cage(c, layout_options(LayoutChoice::Spectral));
    ASSERT_EQ(inv.plan.layout, Layout::Invariant) << inv.plan.layout_note;
    ASSERT_EQ(spec.plan.layout, Layout::Spectral);
    const Positions marked_inv = embed_positions(c, inv, msg, key);
    const Positions marked_spec = embed_positions(c, spec, msg, key);
    // The strongest such attacker averages over the cage's whole group (here the one found on
    // the unmarked original; any subgroup found on a marked copy removes less).
    const SymmetryGroup g = find_symmetry_group(c.topology, c.positions);
    const Positions att_inv = symmetrise(marked_inv, g);
    const Positions att_spec = symmetrise(marked_spec, g);
    const Extraction e_inv = extract(inv.plan, inv.analysis, att_inv, key, msg);
    const Extraction e_spec = extract(spec.plan, spec.analysis, att_spec, key, msg);
    EXPECT_EQ(e_inv.bits_matched, 32u) << file;
    EXPECT_LT(e_inv.false_alarm_probability, 1e-6) << file;
    EXPECT_LT(e_spec.bits_matched, 30u) << file << ": the attack must beat the spectral layout";
    // The two layouts cost about the same displacement (equal energy).
    const double d_inv = rms_displacement(c.positions, marked_inv),
                 d_spec = rms_displacement(c.positions, marked_spec);
    EXPECT_NEAR(d_inv / d_spec, 1.0, 0.05) << file;
    // Symmetrising an invariant-layout mark removes its spectral part and nothing of its
    // carrier part (only the original's own asymmetry moves: 1e-4 of the side on the pawn, 4e-4
    // on the rook), which holds carrier_share of the energy: the joint reading's measured weights
    // then rest on the carriers.
    EXPECT_EQ(e_inv.part, MarkPart::Joint) << file;
    EXPECT_GT(e_inv.carrier_weight, 0.8) << file;
    EXPECT_NEAR(rms_displacement(c.positions, att_inv), std::sqrt(inv.plan.carrier_share) * d_inv,
                0.1 * d_inv)
        << file;
    // Unattacked, both parts are there (the choice between them is blind).
    const Extraction whole = extract(inv.plan, inv.analysis, marked_inv, key, msg);
    EXPECT_EQ(whole.bits_matched, 32u) << file;
    EXPECT_LT(rms_displacement(c.positions, att_spec), 0.6 * d_spec) << file;
  }
}

TEST(InvariantLayout, JointReadingHasBothMarksEnergyUnderNoise) {
  // White noise on the marked cage hits both marks: each alone holds half the energy, the joint
  // reading both. Over all trials the joint reading makes far fewer errors than either mark
  // alone, and per trial at most two bits fewer than the better one. Measured (pawn, rook,
  // helmet; 6 trials each, Gaussian noise of 0.9 % of the side per coordinate): bit errors
  // carriers 27, spectral 61, joint 13 of 576; the joint reading below the better mark in 2 of 18
  // trials, by one bit each.
  std::size_t errors[3] = {0, 0, 0};
  for (const char* file : {"opensubdiv/catmark_pawn.obj", "opensubdiv/catmark_rook.obj",
                           "opensubdiv/catmark_helmet.obj"}) {
    const Cage c = load(file);
    const Prepared inv = prepare_cage(c, layout_options(LayoutChoice::Invariant));
    ASSERT_EQ(inv.plan.layout, Layout::Invariant) << file << ": " << inv.plan.layout_note;
    const double side = bounding_box(c.positions).largest_side();
    for (std::uint64_t t = 0; t < 6; ++t) {
      const Bits msg = message(300 + t);
      const Bytes key = key_of(400 + t);
      Positions noisy = embed_positions(c, inv, msg, key);
      DetRng rng(500 + t);
      for (Eigen::Index i = 0; i < noisy.size(); ++i) noisy(i) += 0.009 * side * rng.normal();
      const std::vector<Extraction> r = extract_readings(inv.plan, inv.analysis, noisy, key, msg);
      ASSERT_EQ(r.size(), 3u);
      ASSERT_EQ(r[2].part, MarkPart::Joint);
      EXPECT_GE(r[2].bits_matched + 2, std::max(r[0].bits_matched, r[1].bits_matched)) << file;
      for (int k = 0; k < 3; ++k) errors[k] += 32 - r[static_cast<std::size_t>(k)].bits_matched;
      const Extraction chosen = extract(inv.plan, inv.analysis, noisy, key, msg);
      EXPECT_EQ(chosen.decoded, r[2].decoded);
    }
  }
  SCOPED_TRACE("errors carriers " + std::to_string(errors[0]) + ", spectral " +
               std::to_string(errors[1]) + ", joint " + std::to_string(errors[2]));
  EXPECT_GE(std::min(errors[0], errors[1]), 10u);  // noisy enough to tell them apart
  EXPECT_LT(3 * errors[2], 2 * std::min(errors[0], errors[1]));
}

TEST(InvariantLayout, AutoChoosesByTheGroup) {
  // An axis of 3 or more turns: symmetry-aware; a mirror, or a half-turn and two mirrors (the
  // helmet, order 4): spectral, with the reason; --layout invariant still marks the helmet so.
  const std::pair<const char*, Layout> cases[] = {
      {"opensubdiv/catmark_pawn.obj", Layout::Invariant},
      {"opensubdiv/catmark_rook.obj", Layout::Invariant},
      {"opensubdiv/catmark_helmet.obj", Layout::Spectral},
      {"opensubdiv/catmark_bishop.obj", Layout::Spectral}};
  for (const auto& [file, layout] : cases) {
    const Prepared p = prepare_cage(load(file), WatermarkOptions{});
    EXPECT_EQ(p.plan.layout, layout) << file << ": " << p.plan.layout_note;
    if (layout == Layout::Spectral) {
      EXPECT_NE(p.plan.layout_note.find("of its energy, spectral layout"), std::string::npos)
          << file << ": " << p.plan.layout_note;
    }
  }
  const Prepared forced =
      prepare_cage(load("opensubdiv/catmark_helmet.obj"), layout_options(LayoutChoice::Invariant));
  EXPECT_EQ(forced.plan.layout, Layout::Invariant) << forced.plan.layout_note;
}

TEST(InvariantLayout, IndependentAttackerAndNoiseInTheInvariantBand) {
  const Cage c = load("opensubdiv/catmark_pawn.obj");
  const Prepared inv = prepare_cage(c, layout_options(LayoutChoice::Invariant));
  ASSERT_EQ(inv.plan.layout, Layout::Invariant);
  const SymmetryGroup g = find_symmetry_group(c.topology, c.positions);
  std::size_t worst = 32;
  for (std::uint64_t t = 0; t < 4; ++t) {
    const Bits msg = message(100 + t);
    const Bytes key = key_of(200 + t);
    const Positions marked = embed_positions(c, inv, msg, key);
    const double own = rms_displacement(c.positions, marked);
    // Nearest-neighbour symmetrisation about the principal axis, over the 24 turns.
    const Positions a = independent_symmetrise(marked, 24);
    const Extraction e = extract(inv.plan, inv.analysis, a, key, msg);
    EXPECT_GE(e.bits_matched, 30u);
    EXPECT_LT(e.false_alarm_probability, 1e-6);
    // Noise first, then the group average: what remains of the noise is in the invariant band,
    // the worst case per unit of distortion. The copy is then about as far from the original as
    // the marked one (an invariant mark leaves the symmetrisation nothing else to remove).
    DetRng rng(300 + t);
    const Positions b = symmetrise(noise_symmetric(marked, 0.002, rng), g);
    EXPECT_LT(rms_displacement(c.positions, b), 1.02 * own);
    const Extraction f = extract(inv.plan, inv.analysis, b, key, msg);
    worst = std::min(worst, f.bits_matched);
    EXPECT_LT(f.false_alarm_probability, 1e-6);
  }
  EXPECT_GE(worst, 30u);
}

TEST(InvariantLayout, TooSymmetricForThePayloadFailsClearlyOrFallsBack) {
  const Cage c = load("opensubdiv/catmark_pawn.obj");
  WatermarkOptions o = layout_options(LayoutChoice::Invariant);
  o.bits = 64;
  o.rate_inverse = 3;
  try {
    (void)prepare_cage(c, o);
    FAIL() << "expected CapacityError";
  } catch (const CapacityError& e) {
    EXPECT_NE(std::string(e.what()).find("invariant carriers"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("order 48"), std::string::npos) << e.what();
  }
  o.layout = LayoutChoice::Auto;
  const Prepared p = prepare_cage(c, o);
  EXPECT_EQ(p.plan.layout, Layout::Spectral);
  EXPECT_NE(p.plan.layout_note.find("spectral layout"), std::string::npos) << p.plan.layout_note;
}

TEST(InvariantLayout, AsymmetricCagesKeepTheSpectralMarkBitForBit) {
  const Cage c = load("libigl-tutorial-data/decimated-knight.off");
  const Prepared a = prepare_cage(c, layout_options(LayoutChoice::Auto));
  const Prepared s = prepare_cage(c, layout_options(LayoutChoice::Spectral));
  ASSERT_EQ(a.plan.layout, Layout::Spectral) << a.plan.layout_note;
  const Bits msg = message(3);
  const Bytes key = key_of(4);
  EXPECT_EQ(embed_positions(c, a, msg, key), embed_positions(c, s, msg, key));
}

TEST(InvariantLayout, VerifySideRecomputesTheSameCarriers) {
  const Cage c = load("opensubdiv/catmark_rook.obj");
  const Prepared p = prepare_cage(c, layout_options(LayoutChoice::Invariant));
  ASSERT_EQ(p.plan.layout, Layout::Invariant);
  Plan plan = p.plan;
  const CageAnalysis a = analyse_for_plan(c, plan);
  ASSERT_EQ(a.carriers.size(), p.analysis.carriers.size());
  const Bits msg = message(7);
  const Bytes key = key_of(8);
  const Extraction e = extract(plan, a, embed_positions(c, p, msg, key), key, msg);
  EXPECT_EQ(e.bits_matched, 32u);
  // A record whose group digest differs is refused.
  plan.symmetry_digest = std::string(64, '0');
  EXPECT_THROW((void)analyse_for_plan(c, plan), RecordError);
}
