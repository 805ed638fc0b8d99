#include "registration/point_index.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <nanoflann.hpp>
#include <string>

#include "core/error.h"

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
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  double inv_cell = 0;
  std::array<std::int64_t, 3> dims{1, 1, 1};
  std::vector<std::uint32_t> start;  // cell c's entries are [start[c], start[c + 1])
  std::vector<std::uint32_t> index;  // original row of each entry
  std::vector<double> xyz;           // its coordinates, 3 per entry

  explicit Grid(const Positions& p) {
    const auto n = static_cast<std::size_t>(p.rows());
    const Eigen::Vector3d lo = p.colwise().minCoeff().transpose(), hi = p.colwise().maxCoeff().transpose();
    const Eigen::Vector3d extent = hi - lo;
    const double largest = extent.maxCoeff();
    double cell = largest > 0 ? largest / std::cbrt(static_cast<double>(n)) : 1.0;
    // ~n/2 cells in the bounding box: a surface's samples fill some of them with a few points.
    auto cells_for = [&](double h) {  // in floating point: no integer overflow while searching
      double total = 1;
      for (int k = 0; k < 3; ++k) total *= std::floor(extent(k) / h) + 1;
      return total;
    };
    const auto target = static_cast<double>(std::max<std::size_t>(1, n / 2));
    while (cell > 0 && cells_for(cell) < target) cell *= 0.8;
    while (cell > 0 && cells_for(cell) > 4 * target) cell *= 1.25;
    if (!(cell > 0)) cell = 1.0;
    origin = lo;
    inv_cell = 1.0 / cell;
    for (int k = 0; k < 3; ++k)
      dims[static_cast<std::size_t>(k)] = std::max<std::int64_t>(1, static_cast<std::int64_t>(extent(k) * inv_cell) + 1);
    const auto cells = static_cast<std::size_t>(dims[0] * dims[1] * dims[2]);
    std::vector<std::uint32_t> of(n);
    start.assign(cells + 1, 0);
    for (std::size_t i = 0; i < n; ++i) {
      of[i] = static_cast<std::uint32_t>(cell_of(p.row(static_cast<Eigen::Index>(i)).transpose()));
      ++start[of[i] + 1];
    }
    for (std::size_t c = 0; c < cells; ++c) start[c + 1] += start[c];
    std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
    index.resize(n);
    xyz.resize(3 * n);
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint32_t e = fill[of[i]]++;
      index[e] = static_cast<std::uint32_t>(i);
      for (int k = 0; k < 3; ++k) xyz[3 * e + static_cast<std::size_t>(k)] = p(static_cast<Eigen::Index>(i), k);
    }
  }
  // Clamped in floating point before the conversion: a far (or non-finite) query must not
  // overflow the integer.
  std::int64_t coord(const Eigen::Vector3d& q, int k) const {
    const double c = std::floor((q(k) - origin(k)) * inv_cell);
    const auto last = static_cast<double>(dims[static_cast<std::size_t>(k)] - 1);
    return c >= 0 ? static_cast<std::int64_t>(std::min(c, last)) : 0;
  }
  std::size_t cell_of(const Eigen::Vector3d& q) const {
    return static_cast<std::size_t>((coord(q, 2) * dims[1] + coord(q, 1)) * dims[0] + coord(q, 0));
  }
};

// Cells a bound's ball may touch before the tree is the cheaper search.
constexpr std::int64_t kMaxGridCells = 64;
constexpr std::uint32_t kNoPoint = UINT32_MAX;

// The nearest point by the grid: every point within distance √best of q (best: the squared
// distance of the candidate idx, e.g. a hint; infinity with idx = kNoPoint for none) lies in
// the cells of that ball's bounding box. Without a candidate, the query's own cell and then the
// rings of cells around it (out to two) give one first. (With a hint, scanning the own cell
// first to shrink the ball was slower: ICP's hints are mostly within a cell already.) Squared distances are summed as nanoflann's L2_Simple_Adaptor sums
// them, so the nearest point is the tree's. False — ask the tree — when the ball spans more than
// kMaxGridCells cells, nothing was found near q, or the nearest distance is an exact tie
// (which the tree breaks by its own visiting order).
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
  auto scan_box = [&](const std::array<std::int64_t, 3>& lo, const std::array<std::int64_t, 3>& hi) {
    // Rows of cells are contiguous entries.
    for (std::int64_t z = lo[2]; z <= hi[2]; ++z)
      for (std::int64_t y = lo[1]; y <= hi[1]; ++y) {
        const auto row = static_cast<std::size_t>((z * g.dims[1] + y) * g.dims[0]);
        scan(g.start[row + static_cast<std::size_t>(lo[0])], g.start[row + static_cast<std::size_t>(hi[0]) + 1]);
      }
  };
  if (idx == kNoPoint) {
    const std::size_t own = g.cell_of(q);
    scan(g.start[own], g.start[own + 1]);
  }
  for (std::int64_t ring = 1; idx == kNoPoint && ring <= 2; ++ring) {
    // Without a candidate: the cubes of cells around the own one (rescanned cells: harmless).
    std::array<std::int64_t, 3> lo{}, hi{};
    for (int k = 0; k < 3; ++k) {
      const std::int64_t c = g.coord(q, k);
      lo[static_cast<std::size_t>(k)] = std::max<std::int64_t>(0, c - ring);
      hi[static_cast<std::size_t>(k)] = std::min<std::int64_t>(g.dims[static_cast<std::size_t>(k)] - 1, c + ring);
    }
    scan_box(lo, hi);
  }
  if (idx == kNoPoint) return false;
  const double r = std::sqrt(best) * (1 + 1e-9);
  std::array<std::int64_t, 3> lo{}, hi{};
  std::int64_t cells = 1;
  for (int k = 0; k < 3; ++k) {
    lo[static_cast<std::size_t>(k)] = g.coord(q - Eigen::Vector3d::Constant(r), k);
    hi[static_cast<std::size_t>(k)] = g.coord(q + Eigen::Vector3d::Constant(r), k);
    cells *= hi[static_cast<std::size_t>(k)] - lo[static_cast<std::size_t>(k)] + 1;
  }
  if (cells > kMaxGridCells) return false;
  scan_box(lo, hi);  // cells seen before are seen again: harmless, the same distances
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
  if (d2 == bound) {  // nothing nearer than the bound: the hint, at its distance summed as nanoflann sums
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
