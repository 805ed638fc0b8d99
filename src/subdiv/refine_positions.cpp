#include <opensubdiv/far/primvarRefiner.h>

#include <string>
#include <vector>

#include "core/error.h"
#include "subdiv/osd_refiner.h"
#include "subdiv/subdivide.h"

namespace cagemark {
namespace {

// Primvar proxy over the same row of k position sets: PrimvarRefiner mixes all k at once,
// so one pass over the topology serves the original and the marked cage alike.
struct Row {
  Positions* sets;
  std::size_t k;
  Eigen::Index i;
  void Clear() {
    for (std::size_t j = 0; j < k; ++j) sets[j].row(i).setZero();
  }
  void AddWithWeight(const Row& s, double w) {
    for (std::size_t j = 0; j < k; ++j) {
      double* d = sets[j].data() + 3 * i;
      const double* x = s.sets[j].data() + 3 * s.i;
      d[0] += w * x[0];
      d[1] += w * x[1];
      d[2] += w * x[2];
    }
  }
};
struct Rows {
  Positions* sets;
  std::size_t k;
  Row operator[](int i) const { return Row{sets, k, i}; }
};

std::vector<Positions> sized(std::size_t k, Eigen::Index rows) {
  std::vector<Positions> v(k);
  for (auto& p : v) p.resize(rows, 3);
  return v;
}

}  // namespace

RefinedPositions refine_positions(const Cage& cage, const std::vector<Positions>& sets, int level,
                                  bool limit) {
  using namespace subdiv_detail;
  check_request(cage, level, limit);
  const auto nc = static_cast<Eigen::Index>(cage.topology.num_vertices);
  for (std::size_t j = 0; j < sets.size(); ++j)
    if (sets[j].rows() != nc)
      throw InputError("position set " + std::to_string(j) + " has " +
                       std::to_string(sets[j].rows()) + " rows but the cage has " +
                       std::to_string(nc) + " vertices; they must match");
  auto refiner = make_refiner(cage, level, limit);
  RefinedPositions out;
  out.level = level;
  out.limit = limit;
  out.topology = last_level_topology(*refiner);
  out.positions = sets;
  const std::size_t k = sets.size();
  if (k == 0) return out;
  Far::PrimvarRefinerReal<double> primvar(*refiner);
  for (int l = 1; l <= level; ++l) {
    std::vector<Positions> next = sized(k, refiner->GetLevel(l).GetNumVertices());
    Rows dst{next.data(), k};  // Interpolate takes dst by non-const reference: an lvalue
    primvar.Interpolate(l, Rows{out.positions.data(), k}, dst);
    out.positions.swap(next);
  }
  if (limit) {
    std::vector<Positions> lim = sized(k, out.positions[0].rows());
    Rows dst{lim.data(), k};
    primvar.Limit(Rows{out.positions.data(), k}, dst);
    out.positions.swap(lim);
  }
  return out;
}

}  // namespace cagemark
