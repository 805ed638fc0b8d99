// Coarser suspects (levels of detail): resampling onto the cage (lod/resample.h) and verify of
// simplified copies of a marked asset.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <filesystem>

#include "attacks/attacks.h"
#include "attacks/tessellate.h"
#include "lod/band_fill.h"
#include "lod/resample.h"
#include "pipeline/embed.h"
#include "pipeline/verify.h"
#include "registration/transform.h"
#include "scene_fixtures.h"
#include "spectral/basis.h"
#include "test_env.h"
#include "torus_cage.h"

using namespace cagemark;
using namespace cagemark::bench;
namespace fs = std::filesystem;

namespace {

Bytes key() {
  const std::string k = "test-lod-key-0123456789abcdef!!!";
  return Bytes(k.begin(), k.end());
}

}  // namespace

TEST(Resample, SurvivorsTakenWhereTheyAreTheRestProjected) {
  const Cage ref = cagemark_test::torus_cage(24, 16);
  const Cage lod = simplify_mesh(ref, ref.num_vertices() / 2);
  ASSERT_LT(lod.num_vertices(), ref.num_vertices());
  DetRng rng(5);
  const Similarity pose = random_similarity(rng, 2.0);
  const ResampleResult r = resample_coarse(ref, lod.topology, pose.apply(lod.positions));
  ASSERT_TRUE(r.ok) << r.reason;
  // Halfedge collapses keep every survivor where it was: each is paired with its own vertex.
  EXPECT_EQ(r.survivors, lod.num_vertices());
  EXPECT_EQ(r.projected, ref.num_vertices() - lod.num_vertices());
  EXPECT_LT(r.rms, 1e-9);
  // Survivors come back to rounding; projected vertices lie within the simplified surface's
  // distance of the cage (a fraction of its edge, ~0.3 here).
  std::size_t exact = 0;
  double worst = 0;
  for (Eigen::Index v = 0; v < ref.positions.rows(); ++v) {
    const double d = (r.cage.row(v) - ref.positions.row(v)).norm();
    exact += d < 1e-9;
    worst = std::max(worst, d);
  }
  EXPECT_EQ(exact, lod.num_vertices());
  EXPECT_LT(worst, 0.2);
}

TEST(BandFill, RecoversTheBandFromTheMeasuredRowsAndMatchesTheDirectNormalEquations) {
  const Cage ref = cagemark_test::torus_cage(24, 16);  // 384 vertices
  const SpectralBasis basis = compute_basis(ref.topology, 40);
  const MarkBand band{&basis.vectors, 1};
  const Eigen::Index n = ref.positions.rows(), m = basis.vectors.cols() - 1;
  DetRng rng(9);
  Eigen::MatrixXd delta(m, 3);
  for (Eigen::Index i = 0; i < delta.size(); ++i) delta(i) = rng.uniform(-0.5, 0.5);
  const Positions marked = ref.positions + basis.vectors.rightCols(m) * delta;
  // A quarter of the rows missing (weight 0, their positions garbage), the rest exact.
  Positions measured = marked;
  Eigen::VectorXd w = Eigen::VectorXd::Ones(n);
  for (Eigen::Index v = 0; v < n; v += 4) {
    w[v] = 0;
    measured.row(v) += Eigen::RowVector3d(5, -3, 2);
  }
  const Positions filled = band_fill(ref.positions, measured, w, band, 1e-9);
  EXPECT_LT((filled - marked).cwiseAbs().maxCoeff(), 1e-6);
  // Mixed weights against the normal equations written out in full.
  for (Eigen::Index v = 1; v < n; v += 3) w[v] = 0.01;
  const Eigen::MatrixXd E = basis.vectors.rightCols(m);
  Eigen::MatrixXd N = E.transpose() * w.asDiagonal() * E;
  N.diagonal().array() += 0.01 * N.trace() / static_cast<double>(m);
  const Positions direct = ref.positions + E * N.ldlt().solve(E.transpose() * w.asDiagonal() *
                                                              (measured - ref.positions));
  EXPECT_LT((band_fill(ref.positions, measured, w, band, 0.01) - direct).cwiseAbs().maxCoeff(),
            1e-9);
  // Nothing measured: no displacement at all.
  EXPECT_EQ(band_fill(ref.positions, measured, Eigen::VectorXd::Zero(n), band, 0.01),
            ref.positions);
}

TEST(Resample, AnotherShapeIsRefused) {
  const Cage ref = cagemark_test::torus_cage(24, 16);
  CAGEMARK_REQUIRE_DATA("opensubdiv/catmark_rook.obj");
  const Cage other = load_cage(test::data_path("opensubdiv/catmark_rook.obj"));
  const Cage lod = simplify_mesh(other, 200);
  const ResampleResult r = resample_coarse(ref, lod.topology, lod.positions);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.reason.find("do not lie on the reference"), std::string::npos) << r.reason;
  // A denser suspect is synchronisation's case, not this one.
  const Cage dense = subdivide_mesh(ref, 1);
  EXPECT_FALSE(resample_coarse(ref, dense.topology, dense.positions).ok);
}

TEST(LodVerify, DuckSimplifiedTo75PercentIsDetected) {
  CAGEMARK_REQUIRE_DATA("draco-testdata/KhronosSampleModels/Duck/glTF/Duck.gltf");
  const std::string dir = (fs::temp_directory_path() / "cagemark_test_lod").string();
  fs::remove_all(dir);
  fs::create_directories(dir);
  EmbedOptions e;
  e.input = test::data_path("draco-testdata/KhronosSampleModels/Duck/glTF/Duck.gltf");
  e.output = dir + "/marked.gltf";
  e.key = key();
  e.message = parse_message("hex:0ddba11c", 32);
  e.distortion = false;
  const std::string record = embed_file(e).record;
  std::unique_ptr<Asset> m = read_asset(e.output);
  Cage marked = m->meshes.at(0).cage;
  resolve_default_scheme(marked);
  for (const auto& [name, lod] :
       {std::pair<std::string, Cage>{"quadric",
                                     simplify_mesh(marked, marked.num_vertices() * 3 / 4)},
        {"placed", simplify_mesh_placed(marked, marked.num_vertices() * 3 / 4)}}) {
    write_scene({lod}, dir + "/" + name + ".glb");
    VerifyOptions o;
    o.suspect = dir + "/" + name + ".glb";
    o.record = record;
    o.key = key();
    const VerifyReport r = verify_file(o);
    ASSERT_EQ(r.cages.size(), 1u);
    EXPECT_TRUE(r.detected) << name;
    EXPECT_EQ(r.cages[0].correspondence, "resampled") << name;
    EXPECT_GE(r.cages[0].extraction.bits_matched, 30u) << name;
  }
  fs::remove_all(dir);
}
