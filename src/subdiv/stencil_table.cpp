#include "subdiv/stencil_table.h"

#include <opensubdiv/far/stencilTable.h>
#include <opensubdiv/far/stencilTableFactory.h>

#include <memory>
#include <string>
#include <vector>

#include "core/error.h"
#include "subdiv/osd_refiner.h"

namespace cagemark {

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
      const std::size_t at = static_cast<std::size_t>(offsets[r]) + static_cast<std::size_t>(k);
      trips.emplace_back(r, index[at], weight[at]);
    }
  SparseRows S(rows, static_cast<Eigen::Index>(cage.topology.num_vertices));
  S.setFromTriplets(trips.begin(), trips.end());  // sums any repeated control index
  return S;
}

}  // namespace cagemark
