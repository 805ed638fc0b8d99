#include "registration/point_index.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <nanoflann.hpp>
#include <string>

#include "core/error.h"
#include "mesh/uniform_grid.h"

namespace cagemark {

namespace {

// nanoflann's dataset adaptor protocol over a row-major #N×3 matrix.
struct RowsAdaptor {
  const Positions* p = nullptr;
  std::size_t kdtree_get_point_count() const { return static_cast<std::size_t>(p->rows()); }
  double kdtree_get_pt(std::size_t i, std::size_t d) const {
    return (*p)(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(d));
  }
  template <class Box>
  bool kdtree_get_bbox(Box&) const {
    return false;  // let nanoflann compute it
  }
};

// nanoflann 1.4.x: L2_Simple_Adaptor (squared distances), uint32_t indices (the default accessor
// type), fixed dimension 3.
using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, RowsAdaptor>,
                                                 RowsAdaptor, 3, std::uint32_t>;

// A uniform grid over the points (cells of ~2 points on a sampled surface; compressed rows:
// each cell's points contiguous, coordinates copied in cell order). It answers the hinted
// queries of ICP's re-pairing, whose bound (the last partner's distance) is usually within a
// cell or two: scanning the few cells the bound's ball touches costs a fraction of a tree
// descent from the root (the moved rook's moment search: ~4M such queries).
struct Grid {
  GridFrame frame;
  std::vector<std::uint32_t> start;  // cell c's entries are [start[c], start[c + 1])
  std::vector<std::uint32_t> index;  // original row of each entry
  std::vector<double> xyz;           // its coordinates, 3 per entry

  explicit Grid(const Positions& p) {
    const auto n = static_cast<std::size_t>(p.rows());
    const Eigen::Vector3d lo = p.colwise().minCoeff().transpose(),
                          hi = p.colwise().maxCoeff().transpose();
    const Eigen::Vector3d extent = hi - lo;
    const double largest = extent.maxCoeff();
    double cell = largest > 0 ? largest / std::cbrt(static_cast<double>(n)) : 1.0;
    // ~n/2 cells in the bounding box: a surface's samples fill some of them with a few points.
    const auto target = static_cast<double>(std::max<std::size_t>(1, n / 2));
    while (cell > 0 && GridFrame::cells_for(extent, cell) < target) cell *= 0.8;
    while (cell > 0 && GridFrame::cells_for(extent, cell) > 4 * target) cell *= 1.25;
    if (!(cell > 0)) cell = 1.0;
    frame = GridFrame(lo, extent, cell);
    fill_cells(
        n, frame.cells(),
        [&](std::size_t i, auto&& f) {
          f(frame.cell_of(p.row(static_cast<Eigen::Index>(i)).transpose()));
        },
        start, index);
    xyz.resize(3 * n);
    for (std::size_t e = 0; e < n; ++e)
      for (int k = 0; k < 3; ++k)
        xyz[3 * e + static_cast<std::size_t>(k)] = p(static_cast<Eigen::Index>(index[e]), k);
  }
};

// Cells a bound's ball may touch before the tree is the cheaper search.
constexpr std::int64_t kMaxGridCells = 64;
constexpr std::uint32_t kNoPoint = UINT32_MAX;

// The nearest point by the grid: every point within distance √best of q (best: the squared
// distance of the candidate idx, e.g. a hint; infinity with idx = kNoPoint for none) lies in
// the cells of that ball's bounding box. Without a candidate, the query's own cell and then the
// rings of cells around it (out to two) give one first. (With a hint, scanning the own cell
// first to shrink the ball was slower: ICP's hints are mostly within a cell already.) Squared
// distances are summed as nanoflann's L2_Simple_Adaptor sums them, so the nearest point is the
// tree's. False — ask the tree — when the ball spans more than kMaxGridCells cells, nothing was
// found near q, or the nearest distance is an exact tie (which the tree breaks by its own visiting
// order).
bool grid_nearest(const Grid& g, const Eigen::Vector3d& q, std::uint32_t& idx, double& best) {
  bool tie = false;
  auto scan = [&](std::uint32_t e0, std::uint32_t e1) {
    for (std::uint32_t e = e0; e < e1; ++e) {
      const double* c = &g.xyz[3 * static_cast<std::size_t>(e)];
      double d2 = 0;
      for (int k = 0; k < 3; ++k) {
        const double diff = q(k) - c[k];
        d2 += diff * diff;
      }
      if (d2 < best) {
        best = d2;
        idx = g.index[e];
        tie = false;
      } else if (d2 == best && g.index[e] != idx) {
        tie = true;
      }
    }
  };
  // Rows of cells are contiguous entries.
  auto scan_box = [&](const GridFrame::Box& b) {
    g.frame.for_each_row(
        b, [&](std::size_t first, std::size_t last) { scan(g.start[first], g.start[last + 1]); });
  };
  const GridFrame& f = g.frame;
  if (idx == kNoPoint) {
    const std::size_t own = f.cell_of(q);
    scan(g.start[own], g.start[own + 1]);
  }
  for (std::int64_t ring = 1; idx == kNoPoint && ring <= 2; ++ring) {
    // Without a candidate: the cubes of cells around the own one (rescanned cells: harmless).
    GridFrame::Box b;
    for (int k = 0; k < 3; ++k) {
      const std::int64_t c = f.coord(q(k), k);
      b.lo[static_cast<std::size_t>(k)] = std::max<std::int64_t>(0, c - ring);
      b.hi[static_cast<std::size_t>(k)] =
          std::min<std::int64_t>(f.dims[static_cast<std::size_t>(k)] - 1, c + ring);
    }
    scan_box(b);
  }
  if (idx == kNoPoint) return false;
  const GridFrame::Box b = f.ball(q, std::sqrt(best) * (1 + 1e-9));
  if (b.count() > kMaxGridCells) return false;
  scan_box(b);  // cells seen before are seen again: harmless, the same distances
  return !tie;
}

}  // namespace

struct PointIndex::Impl {
  Positions points;
  RowsAdaptor adaptor;
  std::unique_ptr<Tree> tree;
  std::unique_ptr<Grid> grid;
};

PointIndex::PointIndex(const Positions& points) : impl_(std::make_unique<Impl>()) {
  if (points.rows() == 0)
    throw InputError("cannot build a nearest-neighbour index over an empty point set");
  if (!points.allFinite())
    throw InputError("point set contains NaN or infinite coordinates; cannot index it");
  if (points.rows() > static_cast<Eigen::Index>(UINT32_MAX))
    throw InputError("point set has " + std::to_string(points.rows()) +
                     " points; at most 2^32 − 1 are supported");
  impl_->points = points;
  impl_->adaptor.p = &impl_->points;
  impl_->tree =
      std::make_unique<Tree>(3, impl_->adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  impl_->tree->buildIndex();
  impl_->grid = std::make_unique<Grid>(impl_->points);
}

PointIndex::~PointIndex() = default;
PointIndex::PointIndex(PointIndex&&) noexcept = default;
PointIndex& PointIndex::operator=(PointIndex&&) noexcept = default;

std::size_t PointIndex::size() const { return static_cast<std::size_t>(impl_->points.rows()); }
const Positions& PointIndex::points() const { return impl_->points; }

PointIndex::Neighbour PointIndex::nearest(const Eigen::Vector3d& q) const {
  {
    std::uint32_t idx = kNoPoint;
    double best = std::numeric_limits<double>::infinity();
    if (grid_nearest(*impl_->grid, q, idx, best)) return {idx, best};
  }
  std::uint32_t idx = 0;
  double d2 = 0;
  nanoflann::KNNResultSet<double, std::uint32_t> rs(1);
  rs.init(&idx, &d2);
  impl_->tree->findNeighbors(rs, q.data(), nanoflann::SearchParams());
  return {idx, d2};
}

PointIndex::Neighbour PointIndex::nearest(const Eigen::Vector3d& q, std::uint32_t hint) const {
  if (hint >= size()) return nearest(q);
  const Eigen::Vector3d h = impl_->points.row(static_cast<Eigen::Index>(hint)).transpose();
  {
    double best = 0;
    for (Eigen::Index k = 0; k < 3; ++k) {
      const double diff = q(k) - h(k);
      best += diff * diff;
    }
    std::uint32_t idx = hint;
    if (grid_nearest(*impl_->grid, q, idx, best)) return {idx, best};
  }
  // Widened so that every point at the hint's distance is still visited in the search's own
  // order (the first one met wins, as in nearest(q)); the hint itself lies inside the bound.
  const double bound = (q - h).squaredNorm() * (1 + 1e-9) + 1e-300;
  std::uint32_t idx = hint;
  double d2 = bound;
  nanoflann::KNNResultSet<double, std::uint32_t> rs(1);
  rs.init(&idx, &d2);
  rs.addPoint(bound, hint);
  impl_->tree->findNeighbors(rs, q.data(), nanoflann::SearchParams());
  if (d2 ==
      bound) {  // nothing nearer than the bound: the hint, at its distance summed as nanoflann sums
    d2 = 0;
    for (Eigen::Index k = 0; k < 3; ++k) {
      const double diff = q(k) - impl_->points(static_cast<Eigen::Index>(idx), k);
      d2 += diff * diff;
    }
  }
  return {idx, d2};
}

std::vector<PointIndex::Neighbour> PointIndex::nearest_k(const Eigen::Vector3d& q,
                                                         std::size_t k) const {
  k = std::min(k, size());
  std::vector<std::uint32_t> idx(k);
  std::vector<double> d2(k);
  nanoflann::KNNResultSet<double, std::uint32_t> rs(k);
  rs.init(idx.data(), d2.data());
  impl_->tree->findNeighbors(rs, q.data(), nanoflann::SearchParams());
  std::vector<Neighbour> out(rs.size());
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = {idx[i], d2[i]};
  return out;
}

std::vector<PointIndex::Neighbour> PointIndex::within(const Eigen::Vector3d& q,
                                                      double radius) const {
  // nanoflann's L2 radius search takes the squared radius and fills (index, squared distance)
  // pairs (1.4 API: std::pair, not ResultItem).
  std::vector<std::pair<std::uint32_t, double>> hits;
  nanoflann::SearchParams params;
  params.sorted = true;
  impl_->tree->radiusSearch(q.data(), radius * radius, hits, params);
  std::vector<Neighbour> out(hits.size());
  for (std::size_t i = 0; i < hits.size(); ++i) out[i] = {hits[i].first, hits[i].second};
  return out;
}

}  // namespace cagemark
