#include "subdiv/reference.h"

#include <memory>
#include <opensubdiv/far/primvarRefiner.h>
#include <opensubdiv/far/stencilTable.h>
#include <opensubdiv/far/stencilTableFactory.h>
#include <string>
#include <vector>

#include "core/error.h"
#include "subdiv/osd_refiner.h"

namespace cagemark {
namespace {

// The primvar interface PrimvarRefiner expects: Clear() and AddWithWeight(src, weight).
struct Point3 {
  double x[3];
  void Clear() { x[0] = x[1] = x[2] = 0; }
  void AddWithWeight(const Point3& s, double w) {
    x[0] += w * s.x[0];
    x[1] += w * s.x[1];
    x[2] += w * s.x[2];
  }
};

}  // namespace

SparseRows stencil_table_matrix(const Cage& cage, int level) {
  using namespace subdiv_detail;
  check_request(cage, level, false);
  if (level == 0) {
    SparseRows I(static_cast<Eigen::Index>(cage.topology.num_vertices),
                 static_cast<Eigen::Index>(cage.topology.num_vertices));
    I.setIdentity();
    return I;
  }
  auto refiner = make_refiner(cage, level, false);
  // One stencil per vertex of the last level over the control vertices; the double-precision
  // table avoids the ~1e-7 error of the float one.
  using Factory = Far::StencilTableFactoryReal<double>;
  Factory::Options opts;
  opts.interpolationMode = Factory::INTERPOLATE_VERTEX;
  opts.generateIntermediateLevels = false;
  opts.generateOffsets = true;
  std::unique_ptr<const Far::StencilTableReal<double>> table(Factory::Create(*refiner, opts));
  if (!table) throw InternalError("OpenSubdiv returned no stencil table");
  const int rows = table->GetNumStencils();
  const int expected = refiner->GetLevel(level).GetNumVertices();
  if (rows != expected)
    throw InternalError("OpenSubdiv stencil table has " + std::to_string(rows) + " stencils for " +
                        std::to_string(expected) + " refined vertices");
  const auto& sizes = table->GetSizes();
  const auto& offsets = table->GetOffsets();
  const auto& index = table->GetControlIndices();
  const auto& weight = table->GetWeights();
  std::vector<Eigen::Triplet<double>> trips;
  trips.reserve(index.size());
  for (int r = 0; r < rows; ++r)
    for (int k = 0; k < sizes[r]; ++k) {
      const std::size_t at = static_cast<std::size_t>(offsets[r] + k);
      trips.emplace_back(r, index[at], weight[at]);
    }
  SparseRows S(rows, static_cast<Eigen::Index>(cage.topology.num_vertices));
  S.setFromTriplets(trips.begin(), trips.end());  // sums any repeated control index
  return S;
}

Positions refine_positions_direct(const Cage& cage, const Positions& positions, int level,
                                  bool limit) {
  using namespace subdiv_detail;
  check_request(cage, level, limit);
  if (positions.rows() != static_cast<Eigen::Index>(cage.topology.num_vertices))
    throw InputError("positions have " + std::to_string(positions.rows()) + " rows but the cage has " +
                     std::to_string(cage.topology.num_vertices) + " vertices; they must match");
  auto refiner = make_refiner(cage, level, limit);
  std::vector<Point3> cur(static_cast<std::size_t>(positions.rows()));
  for (Eigen::Index i = 0; i < positions.rows(); ++i)
    cur[static_cast<std::size_t>(i)] = Point3{{positions(i, 0), positions(i, 1), positions(i, 2)}};
  Far::PrimvarRefinerReal<double> primvar(*refiner);
  for (int l = 1; l <= level; ++l) {
    std::vector<Point3> next(static_cast<std::size_t>(refiner->GetLevel(l).GetNumVertices()));
    Point3* dst = next.data();  // Interpolate takes dst by non-const reference: pass an lvalue
    primvar.Interpolate(l, cur.data(), dst);
    cur.swap(next);
  }
  if (limit) {
    std::vector<Point3> lim(cur.size());
    Point3* dst = lim.data();
    primvar.Limit(cur.data(), dst);
    cur.swap(lim);
  }
  Positions out(static_cast<Eigen::Index>(cur.size()), 3);
  for (std::size_t i = 0; i < cur.size(); ++i)
    for (int k = 0; k < 3; ++k) out(static_cast<Eigen::Index>(i), k) = cur[i].x[k];
  return out;
}

}  // namespace cagemark
