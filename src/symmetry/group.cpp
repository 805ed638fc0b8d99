#include "symmetry/group.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <sstream>
#include <string>

#include "core/error.h"
#include "core/prf.h"
#include "mesh/mesh.h"
#include "registration/correspondence.h"
#include "registration/point_index.h"

namespace cagemark {

namespace {

constexpr std::uint32_t kNoVertex = 0xffffffffu;
/// Anchor image pairs tried at most (a sphere-like cage has many vertices at one distance).
constexpr std::size_t kMaxAnchorPairs = 20000;
/// revolution_group: a vertex may be paired this many tolerances away (the RMS is what counts).
constexpr double kRmsReach = 3.0;
/// Partners considered per vertex image when pairing greedily.
constexpr std::size_t kMatchCandidates = 6;

void check_sizes(const Positions& p, std::size_t n, const char* what) {
  if (static_cast<std::size_t>(p.rows()) != n)
    throw InputError(std::string(what) + ": " + std::to_string(p.rows()) + " positions for " +
                     std::to_string(n) + " vertices");
}

Eigen::Vector3d centroid(const Positions& p) {
  return p.rows() > 0 ? Eigen::Vector3d(p.colwise().mean().transpose()) : Eigen::Vector3d::Zero();
}

/// Least-squares orthogonal R about c with det R = `sign`: minimises Σ |R(x_i − c) − (x_σ(i) − c)|²
/// (Procrustes; the sign constraint flips the weakest singular direction when needed).
Eigen::Matrix3d fit_orthogonal(const Positions& x, const Eigen::Vector3d& c,
                               const std::vector<std::uint32_t>& map, double sign) {
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (Eigen::Index i = 0; i < x.rows(); ++i)
    H += (x.row(i).transpose() - c) *
         (x.row(map[static_cast<std::size_t>(i)]).transpose() - c).transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  if ((svd.matrixV() * svd.matrixU().transpose()).determinant() * sign < 0) D(2, 2) = -1;
  return svd.matrixV() * D * svd.matrixU().transpose();
}

void residuals(const Positions& x, const Eigen::Vector3d& c, double side, SymmetryElement& e) {
  double sum = 0, worst = 0;
  for (Eigen::Index i = 0; i < x.rows(); ++i) {
    const Eigen::Vector3d image = e.R * (x.row(i).transpose() - c) + c;
    const double d = (image - x.row(e.map[static_cast<std::size_t>(i)]).transpose()).norm();
    sum += d * d;
    worst = std::max(worst, d);
  }
  e.rms = x.rows() > 0 ? std::sqrt(sum / static_cast<double>(x.rows())) / side : 0;
  e.max = worst / side;
}

/// Whether σ maps every edge onto an edge (the counts are equal, so edges correspond).
bool maps_edges(const Topology& t, const std::vector<std::uint32_t>& map) {
  std::vector<std::pair<std::uint32_t, std::uint32_t>> edges;
  for (const auto& [a, b] : unique_edges(t)) edges.emplace_back(std::min(a, b), std::max(a, b));
  std::sort(edges.begin(), edges.end());
  for (const auto& [a, b] : edges) {
    const std::pair<std::uint32_t, std::uint32_t> e(std::min(map[a], map[b]),
                                                    std::max(map[a], map[b]));
    if (!std::binary_search(edges.begin(), edges.end(), e)) return false;
  }
  return true;
}

/// Vertex map of the isometry p ↦ R(p − c) + c: each image paired with a vertex within `tol`,
/// the closest pairs first (greedy), so two vertices closer together than the residual still
/// get distinct partners. A quick pass over a few vertices (strided) refuses most wrong poses
/// first. Empty unless every vertex gets a partner.
std::vector<std::uint32_t> nearest_map(const Positions& x, const Eigen::Vector3d& c,
                                       const Eigen::Matrix3d& R, const PointIndex& index,
                                       double tol, bool rms_bound = false) {
  const std::size_t n = static_cast<std::size_t>(x.rows());
  // With rms_bound, a pair may be up to kRmsReach·tol apart and only the RMS must be within tol.
  const double tol2 = rms_bound ? kRmsReach * kRmsReach * tol * tol : tol * tol;
  auto image = [&](std::size_t i) {
    return Eigen::Vector3d(R * (x.row(static_cast<Eigen::Index>(i)).transpose() - c) + c);
  };
  std::size_t stride =
      std::max<std::size_t>(1, static_cast<std::size_t>(0.618 * static_cast<double>(n)));
  while (std::gcd(stride, n) != 1) ++stride;
  for (std::size_t k = 0, i = 0; k < std::min<std::size_t>(n, 16); ++k, i = (i + stride) % n)
    if (index.nearest(image(i)).squared_distance > tol2) return {};
  struct Pair {
    double d2;
    std::uint32_t i, j;
  };
  std::vector<Pair> pairs;
  for (std::size_t i = 0; i < n; ++i) {
    bool any = false;
    for (const auto& nb : index.nearest_k(image(i), kMatchCandidates))
      if (nb.squared_distance <= tol2) {
        pairs.push_back({nb.squared_distance, static_cast<std::uint32_t>(i), nb.index});
        any = true;
      }
    if (!any) return {};
  }
  std::stable_sort(pairs.begin(), pairs.end(),
                   [](const Pair& a, const Pair& b) { return a.d2 < b.d2; });
  std::vector<std::uint32_t> map(n, kNoVertex);
  std::vector<bool> used(n, false);
  std::size_t done = 0;
  for (const Pair& p : pairs)
    if (map[p.i] == kNoVertex && !used[p.j]) {
      map[p.i] = p.j;
      used[p.j] = true;
      ++done;
    }
  // Vertices whose candidates were all taken: the nearest vertex still free (a handful).
  if (done != n) {
    std::vector<std::uint32_t> free;
    for (std::uint32_t j = 0; j < n; ++j)
      if (!used[j]) free.push_back(j);
    for (std::size_t i = 0; i < n; ++i) {
      if (map[i] != kNoVertex) continue;
      const Eigen::Vector3d q = image(i);
      std::size_t best = free.size();
      double best_d2 = tol2;
      for (std::size_t f = 0; f < free.size(); ++f) {
        if (used[free[f]]) continue;
        const double d2 = (q - x.row(free[f]).transpose()).squaredNorm();
        if (d2 <= best_d2) best_d2 = d2, best = f;
      }
      if (best == free.size()) return {};
      map[i] = free[best];
      used[free[best]] = true;
    }
  }
  if (rms_bound) {
    double sum = 0;
    for (std::size_t i = 0; i < n; ++i)
      sum += (image(i) - x.row(static_cast<Eigen::Index>(map[i])).transpose()).squaredNorm();
    if (sum > static_cast<double>(n) * tol * tol) return {};
  }
  return map;
}

/// Orthonormal frame of (u, v): u, the part of v orthogonal to u, and their cross product.
Eigen::Matrix3d frame(const Eigen::Vector3d& u, const Eigen::Vector3d& v) {
  Eigen::Matrix3d F;
  F.col(0) = u.normalized();
  F.col(1) = (v - v.dot(F.col(0)) * F.col(0)).normalized();
  F.col(2) = F.col(0).cross(F.col(1));
  return F;
}

/// The attacker's search: anchors a, a2 (vertices far from the centroid, not collinear with
/// it, with the fewest vertices at their distance from it) and every pair of candidate images
/// (b, b2) at those distances and at a's distance from each other fix a rotation and a
/// reflection; each is kept when its nearest-vertex map is a bijection within tol.
std::vector<SymmetryElement> isometries_by_anchors(const Positions& x, const Eigen::Vector3d& c,
                                                   double tol, bool reflections,
                                                   std::size_t max_order) {
  const std::size_t n = static_cast<std::size_t>(x.rows());
  std::vector<SymmetryElement> out;
  if (n < 3) return out;
  std::vector<double> rho(n);
  for (std::size_t i = 0; i < n; ++i)
    rho[i] = (x.row(static_cast<Eigen::Index>(i)).transpose() - c).norm();
  std::vector<std::uint32_t> by_rho(n);
  for (std::uint32_t i = 0; i < n; ++i) by_rho[i] = i;
  std::stable_sort(by_rho.begin(), by_rho.end(),
                   [&](std::uint32_t a, std::uint32_t b) { return rho[a] < rho[b]; });
  auto same_rho = [&](std::uint32_t a) {  // vertices within tol of a's distance from c
    const auto lo = std::lower_bound(by_rho.begin(), by_rho.end(), rho[a] - tol,
                                     [&](std::uint32_t v, double r) { return rho[v] < r; });
    const auto hi = std::upper_bound(by_rho.begin(), by_rho.end(), rho[a] + tol,
                                     [&](double r, std::uint32_t v) { return r < rho[v]; });
    return std::vector<std::uint32_t>(lo, hi);
  };
  const double rho_max = rho[by_rho.back()];
  if (!(rho_max > 4 * tol)) return out;
  // Deterministic samples of far vertices; the anchor is the one with the fewest candidates.
  std::vector<std::uint32_t> far;
  for (std::uint32_t i = 0; i < n; ++i)
    if (rho[i] >= 0.5 * rho_max) far.push_back(i);
  const std::size_t step = std::max<std::size_t>(1, far.size() / 64);
  auto pick = [&](auto&& admissible) {
    std::uint32_t best = kNoVertex;
    std::size_t fewest = SIZE_MAX;
    for (std::size_t k = 0; k < far.size(); k += step) {
      const std::uint32_t v = far[k];
      if (!admissible(v)) continue;
      const std::size_t count = same_rho(v).size();
      if (count < fewest) fewest = count, best = v;
    }
    return best;
  };
  const std::uint32_t a = pick([](std::uint32_t) { return true; });
  const Eigen::Vector3d ua = x.row(a).transpose() - c;
  const std::uint32_t a2 = pick([&](std::uint32_t v) {
    const Eigen::Vector3d uv = x.row(v).transpose() - c;
    return ua.cross(uv).norm() >= 0.5 * ua.norm() * uv.norm();
  });
  if (a == kNoVertex || a2 == kNoVertex) return out;
  const Eigen::Vector3d ua2 = x.row(a2).transpose() - c;
  const Eigen::Matrix3d Fa = frame(ua, ua2);
  const double dist = (ua2 - ua).norm();
  const PointIndex index(x);
  std::vector<std::vector<std::uint32_t>> seen;
  std::size_t tried = 0;
  for (std::uint32_t b : same_rho(a))
    for (std::uint32_t b2 : same_rho(a2)) {
      if (out.size() + 1 >= max_order || ++tried > kMaxAnchorPairs) return out;
      const Eigen::Vector3d ub = x.row(b).transpose() - c, ub2 = x.row(b2).transpose() - c;
      if (b == b2 || std::abs((ub2 - ub).norm() - dist) > 2 * tol) continue;
      if (ub.cross(ub2).norm() < 0.25 * ub.norm() * ub2.norm()) continue;
      const Eigen::Matrix3d Fb = frame(ub, ub2);
      for (bool mirrored : {false, true}) {
        if (mirrored && !reflections) continue;
        const Eigen::Matrix3d R =
            Fb * (mirrored ? Eigen::Vector3d(1, 1, -1) : Eigen::Vector3d(1, 1, 1)).asDiagonal() *
            Fa.transpose();
        std::vector<std::uint32_t> map = nearest_map(x, c, R, index, tol);
        if (map.empty() || is_identity_map(map) ||
            std::find(seen.begin(), seen.end(), map) != seen.end())
          continue;
        seen.push_back(map);
        SymmetryElement e;
        e.R = fit_orthogonal(x, c, map, mirrored ? -1.0 : 1.0);
        // Consistent: the pose refitted to the map gives the map back. A pose from anchors paired
        // with the wrong images can pair rings near the axis (chords below the tolerance) with
        // other turns than the rest; its refitted pose then pairs them otherwise.
        if (nearest_map(x, c, e.R, index, tol) != map) continue;
        e.map = std::move(map);
        out.push_back(std::move(e));
      }
    }
  return out;
}

/// Adds products a∘b (b first) until the set is closed or holds max_order elements. A product
/// is kept when its refitted pose gives the product's map back (see isometries_by_anchors).
void close_group(std::vector<SymmetryElement>& elements, std::size_t max_order, const Positions& x,
                 const Eigen::Vector3d& c, const PointIndex& index_of_x, double tol) {
  std::map<std::vector<std::uint32_t>, std::size_t> index;
  const PointIndex& points = index_of_x;
  for (std::size_t i = 0; i < elements.size(); ++i) index[elements[i].map] = i;
  for (bool grew = true; grew && elements.size() < max_order;) {
    grew = false;
    const std::size_t n = elements.size();
    for (std::size_t a = 0; a < n && elements.size() < max_order; ++a)
      for (std::size_t b = 0; b < n && elements.size() < max_order; ++b) {
        SymmetryElement p;
        p.map.resize(elements[b].map.size());
        for (std::size_t i = 0; i < p.map.size(); ++i)
          p.map[i] = elements[a].map[elements[b].map[i]];
        if (index.count(p.map)) continue;
        p.R = fit_orthogonal(x, c, p.map,
                             (elements[a].R * elements[b].R).determinant() < 0 ? -1.0 : 1.0);
        index[p.map] = kNoVertex;  // tried
        // A product of automorphisms is one (its map is fixed by the connectivity).
        p.automorphism = elements[a].automorphism && elements[b].automorphism;
        if (!p.automorphism && nearest_map(x, c, p.R, points, tol) != p.map) continue;
        index[p.map] = elements.size();
        elements.push_back(std::move(p));
        grew = true;
      }
  }
}

}  // namespace

SymmetryGroup find_symmetry_group(const Topology& topology, const Positions& x,
                                  const SymmetryOptions& o) {
  check_sizes(x, topology.num_vertices, "find_symmetry_group");
  if (!(o.tolerance >= 0) || !std::isfinite(o.tolerance))
    throw UsageError("symmetry tolerance must be a finite number >= 0, got " +
                     std::to_string(o.tolerance));
  SymmetryGroup g;
  g.tolerance = o.tolerance;
  g.centre = centroid(x);
  SymmetryElement identity;
  identity.automorphism = true;
  identity.map.resize(topology.num_vertices);
  for (std::uint32_t i = 0; i < identity.map.size(); ++i) identity.map[i] = i;
  g.elements.push_back(identity);
  const double side = x.rows() > 0 ? bounding_box(x).largest_side() : 0.0;
  if (!(side > 0) || o.max_order < 2) return g;

  SymmetrySearch search;
  search.tolerance = o.tolerance * side;
  search.max_maps = o.max_order;
  search.reflections = o.reflections;
  search.single_component = true;
  search.trust_connectivity = true;
  auto known = [&](const std::vector<std::uint32_t>& map) {
    return std::any_of(g.elements.begin(), g.elements.end(),
                       [&](const SymmetryElement& e) { return e.map == map; });
  };
  for (const CageSymmetry& s : cage_symmetries(topology, x, search)) {
    if (known(s.map)) continue;
    SymmetryElement e;
    e.map = s.map;
    e.R = fit_orthogonal(x, g.centre, s.map, s.transform.R.determinant() < 0 ? -1.0 : 1.0);
    e.automorphism = true;  // cage_symmetries maps edges onto edges
    g.elements.push_back(std::move(e));
  }
  for (SymmetryElement& e :
       isometries_by_anchors(x, g.centre, o.tolerance * side, o.reflections, o.max_order))
    if (!known(e.map)) {
      e.automorphism = maps_edges(topology, e.map);
      g.elements.push_back(std::move(e));
    }
  close_group(g.elements, o.max_order, x, g.centre, PointIndex(x), o.tolerance * side);
  for (SymmetryElement& e : g.elements) {
    if (!is_identity_map(e.map))
      e.R = fit_orthogonal(x, g.centre, e.map, e.R.determinant() < 0 ? -1.0 : 1.0);
    residuals(x, g.centre, side, e);
  }
  return g;
}

Positions symmetrise(const Positions& x, const SymmetryGroup& g) {
  if (g.elements.empty()) return x;
  check_sizes(x, g.elements.front().map.size(), "symmetrise");
  const Eigen::Vector3d c = centroid(x);
  Positions centred = x.rowwise() - c.transpose();
  Positions sum = Positions::Zero(x.rows(), 3);
  for (const SymmetryElement& e : g.elements) {
    // Row i: R_gᵀ (x_σ(i) − c), as a row vector (x_σ(i) − c)ᵀ R_g.
    for (Eigen::Index i = 0; i < x.rows(); ++i)
      sum.row(i) += centred.row(e.map[static_cast<std::size_t>(i)]) * e.R;
  }
  Positions out = sum / static_cast<double>(g.elements.size());
  out.rowwise() += c.transpose();
  return out;
}

SymmetryGroup revolution_group(const Positions& x, double tolerance, bool reflections) {
  SymmetryGroup g;
  g.tolerance = tolerance;
  g.centre = centroid(x);
  SymmetryElement identity;
  identity.map.resize(static_cast<std::size_t>(x.rows()));
  for (std::uint32_t i = 0; i < identity.map.size(); ++i) identity.map[i] = i;
  g.elements.push_back(identity);
  if (x.rows() < 4) return g;
  const double side = bounding_box(x).largest_side();
  if (!(side > 0)) return g;
  const double tol = tolerance * side;
  const Positions y = x.rowwise() - g.centre.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(y.transpose() * y);
  const Eigen::Vector3d& l = es.eigenvalues();
  int axis = 0;
  double far = -1;
  for (int i = 0; i < 3; ++i) {
    const double d = std::abs(l[i] - (l.sum() - l[i]) / 2);
    if (d > far) far = d, axis = i;
  }
  const Eigen::Vector3d a = es.eigenvectors().col(axis).normalized();
  const PointIndex index(x);
  auto element = [&](const Eigen::Matrix3d& R) {
    SymmetryElement e;
    e.map = nearest_map(x, g.centre, R, index, tol, true);
    e.R = R;
    return e;
  };
  std::size_t fold = 1;
  for (std::size_t N = 64; N >= 2 && fold == 1; --N) {
    const SymmetryElement e =
        element(Eigen::AngleAxisd(2 * M_PI / static_cast<double>(N), a).toRotationMatrix());
    if (!e.map.empty() && !is_identity_map(e.map)) fold = N;
  }
  if (fold == 1) return g;
  std::vector<SymmetryElement> turns;
  for (std::size_t k = 1; k < fold; ++k) {
    SymmetryElement e =
        element(Eigen::AngleAxisd(2 * M_PI * static_cast<double>(k) / static_cast<double>(fold), a)
                    .toRotationMatrix());
    if (e.map.empty()) return g;  // a power of the turn does not fit: no consistent group
    turns.push_back(std::move(e));
  }
  for (SymmetryElement& e : turns) g.elements.push_back(std::move(e));
  if (reflections) {
    // The vertex farthest from the axis fixes the candidate planes.
    Eigen::Index v = 0;
    double best = -1;
    for (Eigen::Index i = 0; i < y.rows(); ++i) {
      const Eigen::Vector3d r = y.row(i).transpose() - a.dot(y.row(i).transpose()) * a;
      if (r.norm() > best) best = r.norm(), v = i;
    }
    const Eigen::Vector3d r = (y.row(v).transpose() - a.dot(y.row(v).transpose()) * a).normalized();
    for (double half : {0.0, M_PI / static_cast<double>(fold)}) {
      const Eigen::Vector3d in_plane = Eigen::AngleAxisd(half, a) * r;
      const Eigen::Vector3d normal = a.cross(in_plane).normalized();
      const Eigen::Matrix3d M = Eigen::Matrix3d::Identity() - 2 * normal * normal.transpose();
      if (element(M).map.empty()) continue;
      std::vector<SymmetryElement> mirrors;
      for (std::size_t k = 0; k < fold; ++k) {
        SymmetryElement e = element(
            Eigen::AngleAxisd(2 * M_PI * static_cast<double>(k) / static_cast<double>(fold), a)
                .toRotationMatrix() *
            M);
        if (e.map.empty()) break;
        mirrors.push_back(std::move(e));
      }
      if (mirrors.size() != fold) continue;
      for (SymmetryElement& e : mirrors) g.elements.push_back(std::move(e));
      break;
    }
  }
  for (SymmetryElement& e : g.elements) residuals(x, g.centre, side, e);
  return g;
}

std::string group_digest(const SymmetryGroup& g) {
  std::vector<std::vector<std::uint32_t>> maps;
  for (const SymmetryElement& e : g.elements) maps.push_back(e.map);
  std::sort(maps.begin(), maps.end());
  std::string bytes;
  for (const auto& m : maps)
    for (std::uint32_t v : m)
      for (int b = 0; b < 4; ++b) bytes.push_back(static_cast<char>((v >> (8 * b)) & 0xffu));
  return to_hex(sha256(bytes));
}

GroupSummary summarise(const SymmetryGroup& g) {
  GroupSummary s;
  s.order = g.order();
  std::vector<std::pair<Eigen::Vector3d, std::size_t>>
      axes;  // axis (up to sign), rotations about it
  for (const SymmetryElement& e : g.elements) {
    s.worst_rms = std::max(s.worst_rms, e.rms);
    if (is_identity_map(e.map)) continue;
    if (e.R.determinant() > 0) {
      ++s.rotations;
      const Eigen::Vector3d axis = Eigen::AngleAxisd(e.R).axis();
      auto it = std::find_if(axes.begin(), axes.end(),
                             [&](const auto& a) { return std::abs(a.first.dot(axis)) > 0.999; });
      if (it == axes.end())
        axes.emplace_back(axis, 1);
      else
        ++it->second;
    } else if (std::abs(e.R.trace() - 1.0) < 1e-3 && (e.R - e.R.transpose()).norm() < 1e-3) {
      ++s.reflections;  // eigenvalues (−1, 1, 1): a mirror plane
    } else {
      ++s.rotoreflections;
    }
  }
  for (const auto& a : axes) s.fold = std::max(s.fold, a.second + 1);
  std::ostringstream t;
  t << "order " << s.order;
  if (s.order > 1) {
    t << ":";
    if (s.fold > 1) t << " " << s.fold << "-fold axis,";
    t << " " << s.rotations << " rotation" << (s.rotations == 1 ? "" : "s") << ", " << s.reflections
      << " reflection" << (s.reflections == 1 ? "" : "s");
    if (s.rotoreflections) t << ", " << s.rotoreflections << " rotatory reflections";
  } else {
    t << " (no symmetry)";
  }
  s.text = t.str();
  return s;
}

nlohmann::json group_json(const SymmetryGroup& g) {
  const GroupSummary s = summarise(g);
  return {{"order", s.order},
          {"fold", s.fold},
          {"rotations", s.rotations},
          {"reflections", s.reflections},
          {"rotatory_reflections", s.rotoreflections},
          {"worst_rms", s.worst_rms},
          {"tolerance", g.tolerance},
          {"description", s.text},
          {"digest", group_digest(g)}};
}

}  // namespace cagemark
