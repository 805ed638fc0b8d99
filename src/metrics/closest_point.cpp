#include "metrics/closest_point.h"

#include <CGAL/AABB_primitive.h>
#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/Simple_cartesian.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <boost/iterator/counting_iterator.hpp>
#include <boost/property_map/property_map.hpp>
#include <cmath>
#include <limits>
#include <string>

#include "core/error.h"
#include "mesh/uniform_grid.h"

namespace cagemark {
namespace {

using K = CGAL::Simple_cartesian<double>;
using CPoint = K::Point_3;
using CTriangle = K::Triangle_3;

// Primitives are bare triangle indices; the triangle is assembled from the shared vertex array
// when CGAL asks for it. Storing CGAL triangles instead would add 72 bytes per triangle, and
// touching fresh memory (page faults) costs more than these few loads on small machines.
struct TriangleSource {
  const Positions* vertices;
  const std::vector<std::array<std::uint32_t, 3>>* triangles;
  CPoint point(std::uint32_t t, int k) const {
    const auto v = static_cast<Eigen::Index>((*triangles)[t][static_cast<std::size_t>(k)]);
    return CPoint((*vertices)(v, 0), (*vertices)(v, 1), (*vertices)(v, 2));
  }
};
struct TriangleMap {
  using key_type = std::uint32_t;
  using value_type = CTriangle;
  using reference = CTriangle;
  using category = boost::readable_property_map_tag;
  TriangleSource src{};
  friend CTriangle get(const TriangleMap& m, std::uint32_t t) {
    return CTriangle(m.src.point(t, 0), m.src.point(t, 1), m.src.point(t, 2));
  }
};
struct ReferencePointMap {
  using key_type = std::uint32_t;
  using value_type = CPoint;
  using reference = CPoint;
  using category = boost::readable_property_map_tag;
  TriangleSource src{};
  friend CPoint get(const ReferencePointMap& m, std::uint32_t t) { return m.src.point(t, 0); }
};
using Primitive =
    CGAL::AABB_primitive<std::uint32_t, TriangleMap, ReferencePointMap,
                         /*ExternalPropertyMaps=*/CGAL::Tag_true, /*CacheDatum=*/CGAL::Tag_false>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<K, Primitive>>;

TrianglePoint on_segment(const Eigen::Vector3d& q, const Eigen::Vector3d& a,
                         const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0 ? std::clamp((q - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return {a + t * ab, Eigen::Vector3d(1 - t, t, 0)};
}

// A zero-area triangle is the union of its edges: take the nearest of the three.
TrianglePoint degenerate_closest(const Eigen::Vector3d& q, const Eigen::Vector3d& a,
                                 const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  TrianglePoint best = on_segment(q, a, b);
  TrianglePoint bc = on_segment(q, b, c);
  bc.barycentric = Eigen::Vector3d(0, bc.barycentric[0], bc.barycentric[1]);
  TrianglePoint ca = on_segment(q, c, a);
  ca.barycentric = Eigen::Vector3d(ca.barycentric[1], 0, ca.barycentric[0]);
  for (const TrianglePoint* t : {&bc, &ca})
    if ((q - t->point).squaredNorm() < (q - best.point).squaredNorm()) best = *t;
  return best;
}

CPoint to_cgal(const Eigen::Vector3d& p) { return CPoint(p.x(), p.y(), p.z()); }

}  // namespace

// Voronoi-region walk over the triangle's vertices, edges and face (Ericson, "Real-Time
// Collision Detection", §5.1.5): dot products only, so barycentrics come out directly.
TrianglePoint closest_on_triangle(const Eigen::Vector3d& q, const Eigen::Vector3d& a,
                                  const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a;
  // sin(angle) below ~1e-14: the region tests below would divide by ~0.
  if (ab.cross(ac).squaredNorm() <= 1e-28 * ab.squaredNorm() * ac.squaredNorm())
    return degenerate_closest(q, a, b, c);
  const Eigen::Vector3d ap = q - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return {a, Eigen::Vector3d(1, 0, 0)};
  const Eigen::Vector3d bp = q - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return {b, Eigen::Vector3d(0, 1, 0)};
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    return {a + v * ab, Eigen::Vector3d(1 - v, v, 0)};
  }
  const Eigen::Vector3d cp = q - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return {c, Eigen::Vector3d(0, 0, 1)};
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    return {a + w * ac, Eigen::Vector3d(1 - w, 0, w)};
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return {b + w * (c - b), Eigen::Vector3d(0, 1 - w, w)};
  }
  const double denom = 1.0 / (va + vb + vc);
  const double v = vb * denom, w = vc * denom;
  return {a + v * ab + w * ac, Eigen::Vector3d(1 - v - w, v, w)};
}

namespace {

// A uniform grid over the triangles' bounding boxes (cells about the size of a triangle), for
// hinted queries: the closest triangle lies within the hint's distance, so only the cells of that
// ball's box are scanned, each triangle culled by its own box first. Answers are CGAL's: a unique
// nearest triangle (ahead of every other by a margin far above rounding) is returned directly,
// and anything closer to a tie — which CGAL breaks by its traversal order — goes to the tree.
struct TriangleGrid {
  bool usable = false;
  GridFrame frame;
  double tie_margin = 0;
  std::vector<std::uint32_t> start, entry;
  std::vector<std::array<double, 6>> box;  // per triangle: min xyz, max xyz

  GridFrame::Box cells_of(std::size_t t) const {
    const std::array<double, 6>& b = box[t];
    return frame.box(Eigen::Vector3d(b[0], b[1], b[2]), Eigen::Vector3d(b[3], b[4], b[5]));
  }
  void build(const Positions& v, const std::vector<std::array<std::uint32_t, 3>>& tris) {
    const std::size_t nt = tris.size();
    box.resize(nt);
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()),
                    hi = -lo;
    double size_sum = 0;
    for (std::size_t t = 0; t < nt; ++t) {
      std::array<double, 6>& b = box[t];
      for (int k = 0; k < 3; ++k) {
        const double x0 = v(tris[t][0], k), x1 = v(tris[t][1], k), x2 = v(tris[t][2], k);
        b[static_cast<std::size_t>(k)] = std::min({x0, x1, x2});
        b[static_cast<std::size_t>(k) + 3] = std::max({x0, x1, x2});
        lo(k) = std::min(lo(k), b[static_cast<std::size_t>(k)]);
        hi(k) = std::max(hi(k), b[static_cast<std::size_t>(k) + 3]);
      }
      size_sum += std::max({b[3] - b[0], b[4] - b[1], b[5] - b[2]});
    }
    const Eigen::Vector3d extent = hi - lo;
    const double diagonal = extent.norm();
    if (!(diagonal > 0) || nt == 0) return;
    tie_margin = 1e-12 * diagonal;
    double cell = std::max(1.5 * size_sum / static_cast<double>(nt), 1e-9 * diagonal);
    while (GridFrame::cells_for(extent, cell) > 8.0 * static_cast<double>(nt) + 64) cell *= 1.25;
    frame = GridFrame(lo, extent, cell);
    // Give up (CGAL alone) when huge triangles would spread over far more cells than there are
    // triangles.
    std::uint64_t total = 0;
    const std::uint64_t budget = 32 * static_cast<std::uint64_t>(nt) + 4096;
    for (std::size_t t = 0; t < nt && total <= budget; ++t)
      total += static_cast<std::uint64_t>(cells_of(t).count());
    if (total > budget) return;
    fill_cells(
        nt, frame.cells(),
        [&](std::size_t t, auto&& f) {
          frame.for_each_row(cells_of(t), [&](std::size_t first, std::size_t last) {
            for (std::size_t c = first; c <= last; ++c) f(c);
          });
        },
        start, entry);
    usable = true;
  }
};

// Cells a hinted query may scan before the tree is the cheaper search.
constexpr std::int64_t kMaxQueryCells = 64;

}  // namespace

struct TriangleIndex::Impl {
  Positions vertices;
  std::vector<std::array<std::uint32_t, 3>> triangles;
  Tree tree;  // refers to vertices/triangles above: Impl never moves (it lives behind a pointer)
  TriangleGrid grid;

  Eigen::Vector3d corner(std::uint32_t t, int k) const {
    return vertices.row(triangles[t][static_cast<std::size_t>(k)]).transpose();
  }
  // CGAL finds the triangle; the point and barycentrics are recomputed on it so that
  // point == Σ w_k v_k holds to rounding and `distance` is the distance to that point.
  Hit finish(const Eigen::Vector3d& q, std::uint32_t t) const {
    const TrianglePoint tp = closest_on_triangle(q, corner(t, 0), corner(t, 1), corner(t, 2));
    return Hit{(q - tp.point).norm(), t, tp.point, tp.barycentric};
  }
};

TriangleIndex::TriangleIndex(Positions vertices,
                             std::vector<std::array<std::uint32_t, 3>> triangles, bool accelerate,
                             bool grid)
    : impl_(std::make_unique<Impl>()) {
  if (triangles.empty())
    throw InputError("closest-point index needs at least one triangle; the surface is empty");
  if (!vertices.allFinite())
    throw InputError("closest-point index: vertex coordinates must be finite numbers");
  const auto nv = static_cast<std::uint64_t>(vertices.rows());
  for (const auto& t : triangles)
    for (auto v : t)
      if (v >= nv)
        throw InputError("closest-point index: a triangle references vertex " + std::to_string(v) +
                         " but there are only " + std::to_string(nv) + " vertices");
  impl_->vertices = std::move(vertices);
  impl_->triangles = std::move(triangles);
  const TriangleSource src{&impl_->vertices, &impl_->triangles};
  const auto count = static_cast<std::uint32_t>(impl_->triangles.size());
  impl_->tree.insert(boost::counting_iterator<std::uint32_t>(0),
                     boost::counting_iterator<std::uint32_t>(count), TriangleMap{src},
                     ReferencePointMap{src});
  // Build everything now: later const queries then never trigger a lazy (locked) build.
  impl_->tree.build();
  if (grid) impl_->grid.build(impl_->vertices, impl_->triangles);
  if (accelerate)
    impl_->tree.accelerate_distance_queries();
  else
    impl_->tree.do_not_accelerate_distance_queries();
}

TriangleIndex::~TriangleIndex() = default;
TriangleIndex::TriangleIndex(TriangleIndex&&) noexcept = default;
TriangleIndex& TriangleIndex::operator=(TriangleIndex&&) noexcept = default;

std::size_t TriangleIndex::size() const { return impl_->triangles.size(); }

TriangleIndex::Hit TriangleIndex::closest(const Eigen::Vector3d& query) const {
  const auto pp = impl_->tree.closest_point_and_primitive(to_cgal(query));
  return impl_->finish(query, pp.second);
}

TriangleIndex::Hit TriangleIndex::hinted(const Eigen::Vector3d& query, std::uint32_t hint_triangle,
                                         bool any_tie) const {
  if (hint_triangle >= impl_->triangles.size())
    throw UsageError("closest-point hint triangle " + std::to_string(hint_triangle) +
                     " is out of range; the index holds " +
                     std::to_string(impl_->triangles.size()) + " triangles");
  // Start from the nearest point of the hint triangle: the tighter the start, the fewer boxes.
  const Hit start = impl_->finish(query, hint_triangle);
  const TriangleGrid& g = impl_->grid;
  if (g.usable) {
    std::uint32_t best = hint_triangle;
    double best_d = start.distance, other_d = std::numeric_limits<double>::infinity();
    auto scan = [&](std::size_t c) {
      for (std::uint32_t e = g.start[c]; e < g.start[c + 1]; ++e) {
        const std::uint32_t t = g.entry[e];
        if (t == best) continue;
        // Box culling against the runner-up bound: what can neither win nor tie is skipped.
        const double bound = std::min(other_d, best_d + g.tie_margin);
        const std::array<double, 6>& b = g.box[t];
        double d2 = 0;
        for (int k = 0; k < 3; ++k) {
          const double below = b[static_cast<std::size_t>(k)] - query(k),
                       above = query(k) - b[static_cast<std::size_t>(k) + 3];
          const double out = std::max({below, above, 0.0});
          d2 += out * out;
        }
        if (d2 > bound * bound) continue;
        const double d = (query - closest_on_triangle(query, impl_->corner(t, 0),
                                                      impl_->corner(t, 1), impl_->corner(t, 2))
                                      .point)
                             .norm();
        if (d < best_d) {
          other_d = best_d;
          best_d = d;
          best = t;
        } else {
          other_d = std::min(other_d, d);
        }
      }
    };
    // The query's own cell first (it usually holds the nearest triangle), then every cell of the
    // box of the ball that is left: within the best distance so far (every triangle nearer than
    // it, or tied with it, has its box there).
    const std::size_t own_cell = g.frame.cell_of(query);
    scan(own_cell);
    const GridFrame::Box b = g.frame.ball(query, best_d + g.tie_margin);
    if (b.count() <= kMaxQueryCells) {
      g.frame.for_each_row(b, [&](std::size_t first, std::size_t last) {
        for (std::size_t c = first; c <= last; ++c)
          if (c != own_cell) scan(c);
      });
      // A clear winner is the tree's answer too; a near tie is the tree's to break (unless any
      // of the tied triangles will do).
      if (any_tie || other_d > best_d + g.tie_margin + 1e-9 * best_d)
        return impl_->finish(query, best);
    }
  }
  const Tree::Point_and_primitive_id hint(to_cgal(start.point), hint_triangle);
  const auto pp = impl_->tree.closest_point_and_primitive(to_cgal(query), hint);
  return impl_->finish(query, pp.second);
}

TriangleIndex::Hit TriangleIndex::closest(const Eigen::Vector3d& query,
                                          std::uint32_t hint_triangle) const {
  return hinted(query, hint_triangle, false);
}

TriangleIndex::Hit TriangleIndex::closest_any_tie(const Eigen::Vector3d& query,
                                                  std::uint32_t hint_triangle) const {
  return hinted(query, hint_triangle, true);
}

}  // namespace cagemark
