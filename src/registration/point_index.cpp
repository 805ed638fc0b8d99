#include "registration/point_index.h"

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

}  // namespace

struct PointIndex::Impl {
  Positions points;
  RowsAdaptor adaptor;
  std::unique_ptr<Tree> tree;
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
}

PointIndex::~PointIndex() = default;
PointIndex::PointIndex(PointIndex&&) noexcept = default;
PointIndex& PointIndex::operator=(PointIndex&&) noexcept = default;

std::size_t PointIndex::size() const { return static_cast<std::size_t>(impl_->points.rows()); }
const Positions& PointIndex::points() const { return impl_->points; }

PointIndex::Neighbour PointIndex::nearest(const Eigen::Vector3d& q) const {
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
