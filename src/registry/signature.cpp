#include "registry/signature.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "mesh/mesh.h"
#include "subdiv/subdivide.h"

namespace cagemark {

namespace {

/// Radon's 7-point rule on a triangle, exact for polynomials of degree 5 (our integrands are of
/// degree ≤ 4 in centred coordinates, so the moments are exact whatever the triangle size —
/// a coarse cage and its dense tessellation are measured the same way).
struct QuadPoint {
  double a, b, c, w;
};
const std::array<QuadPoint, 7>& radon7() {
  static const std::array<QuadPoint, 7> q = [] {
    const double s = std::sqrt(15.0);
    const double a1 = (6 - s) / 21, b1 = (9 + 2 * s) / 21, w1 = (155 - s) / 1200;
    const double a2 = (6 + s) / 21, b2 = (9 - 2 * s) / 21, w2 = (155 + s) / 1200;
    return std::array<QuadPoint, 7>{{{1.0 / 3, 1.0 / 3, 1.0 / 3, 9.0 / 40},
                                     {a1, a1, b1, w1},
                                     {a1, b1, a1, w1},
                                     {b1, a1, a1, w1},
                                     {a2, a2, b2, w2},
                                     {a2, b2, a2, w2},
                                     {b2, a2, a2, w2}}};
  }();
  return q;
}

}  // namespace

SurfaceSignature surface_signature(const Topology& t, const Positions& p) {
  if (static_cast<std::size_t>(p.rows()) != t.num_vertices)
    throw InputError("signature: " + std::to_string(p.rows()) + " positions for " +
                     std::to_string(t.num_vertices) + " vertices");
  if (!p.allFinite()) throw InputError("signature: the mesh has non-finite coordinates");
  // Polygons of four or more corners are split into triangles about their corner centroid:
  // a split that does not depend on which corner a face's list starts with nor on its
  // orientation, so relabelled copies of a non-planar quad cage (where a first-corner fan would
  // pick the other diagonal) have the same signature to rounding. Triangles are taken as they are.
  // Work relative to the bounding-box centre so that far-away meshes lose no precision.
  const Eigen::Vector3d origin = p.rows() ? bounding_box(p).center() : Eigen::Vector3d::Zero();
  auto at = [&](std::uint32_t v) -> Eigen::Vector3d { return p.row(v).transpose() - origin; };
  std::vector<std::array<Eigen::Vector3d, 3>> tris;
  tris.reserve(t.face_vertices.size());
  std::size_t o = 0;
  for (const std::uint32_t n : t.face_sizes) {
    if (n == 3) {
      tris.push_back(
          {at(t.face_vertices[o]), at(t.face_vertices[o + 1]), at(t.face_vertices[o + 2])});
    } else if (n > 3) {
      Eigen::Vector3d c = Eigen::Vector3d::Zero();
      for (std::size_t i = 0; i < n; ++i) c += at(t.face_vertices[o + i]);
      c /= static_cast<double>(n);
      for (std::size_t i = 0; i < n; ++i)
        tris.push_back({c, at(t.face_vertices[o + i]), at(t.face_vertices[o + (i + 1) % n])});
    }
    o += n;
  }
  if (tris.empty()) throw InputError("signature: the mesh has no faces");

  double area = 0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  std::vector<double> areas(tris.size());
  for (std::size_t i = 0; i < tris.size(); ++i) {
    const Eigen::Vector3d &a = tris[i][0], &b = tris[i][1], &c = tris[i][2];
    areas[i] = 0.5 * (b - a).cross(c - a).norm();
    area += areas[i];
    centroid += areas[i] * (a + b + c) / 3.0;
  }
  if (!(area > 0))
    throw InputError("signature: the mesh has no surface area (degenerate faces only)");
  centroid /= area;

  Eigen::Matrix3d m2 = Eigen::Matrix3d::Zero();
  Eigen::Vector3d v3 = Eigen::Vector3d::Zero();
  double s4 = 0;
  for (std::size_t i = 0; i < tris.size(); ++i) {
    if (areas[i] == 0) continue;
    const Eigen::Vector3d a = tris[i][0] - centroid, b = tris[i][1] - centroid,
                          c = tris[i][2] - centroid;
    for (const QuadPoint& q : radon7()) {
      const Eigen::Vector3d x = q.a * a + q.b * b + q.c * c;
      const double w = areas[i] * q.w, r2 = x.squaredNorm();
      m2.noalias() += w * x * x.transpose();
      v3 += (w * r2) * x;
      s4 += w * r2 * r2;
    }
  }
  m2 /= area;
  v3 /= area;
  s4 /= area;
  const double er2 = m2.trace();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(m2, Eigen::EigenvaluesOnly);
  const Eigen::Vector3d& ev = es.eigenvalues();  // ascending
  const double l1 = std::max(ev(2), 0.0), l2 = std::max(ev(1), 0.0), l3 = std::max(ev(0), 0.0);
  if (!(l1 > 0) || !(er2 > 0)) throw InputError("signature: the surface has no extent");
  SurfaceSignature s;
  s.area = area;
  s.f = {l2 / l1, l3 / l1, s4 / (er2 * er2), v3.norm() / std::pow(er2, 1.5)};
  return s;
}

VertexSignature vertex_signature(const Topology& t, const Positions& p) {
  VertexSignature s;
  s.vertices = t.num_vertices;
  s.faces = t.num_faces();
  const Eigen::Index n = p.rows();
  if (n < 4 || !p.allFinite()) return s;
  const Eigen::RowVector3d mean = p.colwise().mean();
  const Eigen::MatrixXd x = p.rowwise() - mean;
  const Eigen::Matrix3d cov = (x.transpose() * x) / static_cast<double>(n);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  const Eigen::Vector3d& d = es.eigenvalues();
  // Flat vertex sets have no affine frame: their whitening would only amplify rounding.
  if (!(d(0) > 1e-10 * d(2))) return s;
  const Eigen::Matrix3d w = es.eigenvectors() * d.cwiseSqrt().cwiseInverse().asDiagonal();
  const Eigen::MatrixXd y = x * w;  // n by 3, identity covariance
  double b2 = 0;
  double m3[3][3][3] = {};
  for (Eigen::Index i = 0; i < n; ++i) {
    const double r2 = y.row(i).squaredNorm();
    b2 += r2 * r2;
    for (int a = 0; a < 3; ++a)
      for (int b = a; b < 3; ++b)
        for (int c = b; c < 3; ++c) m3[a][b][c] += y(i, a) * y(i, b) * y(i, c);
  }
  double b1 = 0;
  for (int a = 0; a < 3; ++a)
    for (int b = a; b < 3; ++b)
      for (int c = b; c < 3; ++c) {
        // Multiplicity of (a,b,c) among the 27 ordered index triples.
        const int mult = (a == b && b == c) ? 1 : (a == b || b == c) ? 3 : 6;
        const double m = m3[a][b][c] / static_cast<double>(n);
        b1 += mult * m * m;
      }
  s.valid = true;
  s.skewness = b1;
  s.kurtosis = b2 / static_cast<double>(n);
  return s;
}

std::vector<LevelSignature> reference_signatures(const Cage& cage, std::size_t max_faces) {
  std::vector<LevelSignature> out;
  out.push_back({"cage", surface_signature(cage.topology, cage.positions)});
  // Faces after one uniform step: every n-gon becomes n quads (Catmull-Clark, bilinear) or a
  // triangle 4 triangles (Loop); each further step multiplies by 4.
  std::size_t level1 = 0;
  for (auto s : cage.topology.face_sizes) level1 += cage.tags.scheme == Scheme::Loop ? 4 : s;
  struct Want {
    const char* name;
    int level;
    bool limit;
  };
  for (const Want& w : {Want{"1", 1, false}, Want{"2", 2, false}, Want{"limit", 2, true}}) {
    const std::size_t faces = level1 << (2 * (w.level - 1));
    if (faces > max_faces) continue;
    try {
      RefinedPositions r = refine_positions(cage, {cage.positions}, w.level, w.limit);
      out.push_back({w.name, surface_signature(r.topology, r.positions.at(0))});
    } catch (const Error&) {
      // OpenSubdiv refuses some tag combinations at some levels: that level is simply not indexed.
    }
  }
  return out;
}

double signature_distance(const SurfaceSignature& a, const SurfaceSignature& b,
                          const std::array<double, kSignatureDims>& half_widths) {
  double d = 0;
  for (std::size_t i = 0; i < kSignatureDims; ++i)
    d = std::max(d, std::abs(a.f[i] - b.f[i]) / half_widths[i]);
  return d;
}

}  // namespace cagemark
