#include "sync/curvature.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "core/error.h"

namespace cagemark {

namespace {

// Reads the two tangent eigenpairs of a tensor as principal curvatures. The directions are
// swapped (Cohen-Steiner & Morvan): the eigenvalue of eigenvector v is the curvature across v.
Principal read_pair(double la, const Eigen::Vector3d& va, double lb, const Eigen::Vector3d& vb,
                    const Eigen::Vector3d& normal) {
  Principal p;
  p.normal = normal;
  if (la >= lb) {
    p.k_max = la;
    p.k_min = lb;
    p.d_max = vb;
  } else {
    p.k_max = lb;
    p.k_min = la;
    p.d_max = va;
  }
  // Re-orthonormalise against the normal and complete a right-handed frame.
  p.d_max = (p.d_max - p.d_max.dot(normal) * normal).normalized();
  p.d_min = normal.cross(p.d_max);
  return p;
}

}  // namespace

Principal principal_curvatures(const Eigen::Matrix3d& tensor, const Eigen::Vector3d& orientation) {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(0.5 * (tensor + tensor.transpose()));
  const Eigen::Vector3d& l = es.eigenvalues();
  int n = 0;
  for (int i = 1; i < 3; ++i)
    if (std::abs(l(i)) < std::abs(l(n))) n = i;
  const int a = (n + 1) % 3, b = (n + 2) % 3;
  Eigen::Vector3d normal = es.eigenvectors().col(n);
  if (normal.dot(orientation) < 0) normal = -normal;
  return read_pair(l(a), es.eigenvectors().col(a), l(b), es.eigenvectors().col(b), normal);
}

Principal tangent_principal_curvatures(const Eigen::Matrix3d& tensor,
                                       const Eigen::Vector3d& normal) {
  // Tangent basis (u, w) of the normal, then the 2×2 restriction: its eigenpairs are exact
  // tangent directions, whatever the tensor does along the normal.
  const Eigen::Vector3d n = normal.normalized();
  const Eigen::Vector3d helper =
      std::abs(n.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d u = n.cross(helper).normalized(), w = n.cross(u);
  const Eigen::Matrix3d sym = 0.5 * (tensor + tensor.transpose());
  const double a = u.dot(sym * u), b = u.dot(sym * w), c = w.dot(sym * w);
  // Closed-form symmetric 2×2 eigen-decomposition.
  const double mean = 0.5 * (a + c), half_diff = 0.5 * (a - c);
  const double r = std::hypot(half_diff, b);
  const double theta = 0.5 * std::atan2(b, half_diff);  // direction of the larger eigenvalue
  const Eigen::Vector3d v_large = std::cos(theta) * u + std::sin(theta) * w;
  const Eigen::Vector3d v_small = n.cross(v_large);
  return read_pair(mean + r, v_large, mean - r, v_small, n);
}

CurvatureField::CurvatureField(const SurfaceMesh& mesh, double radius)
    : mesh_(mesh), radius_(radius) {
  if (!(radius > 0) || !std::isfinite(radius))
    throw UsageError("curvature: the neighbourhood radius must be a positive number, got " +
                     std::to_string(radius));
  const std::size_t nt = mesh.num_triangles();
  std::vector<Eigen::Matrix3d> tensor(nt, Eigen::Matrix3d::Zero());
  for (std::size_t t = 0; t < nt; ++t) {
    const auto& f = mesh.triangles[t];
    const Eigen::Vector3d n1 = mesh.face_normals.row(static_cast<Eigen::Index>(t));
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t other = mesh.across[t][static_cast<std::size_t>(k)];
      if (other == kNoFace) continue;  // boundary: no dihedral angle
      const Eigen::Vector3d n2 = mesh.face_normals.row(other);
      const Eigen::Vector3d e = mesh.vertices.row(f[static_cast<std::size_t>((k + 1) % 3)]) -
                                mesh.vertices.row(f[static_cast<std::size_t>(k)]);
      const double len = e.norm();
      if (!(len > 0)) continue;
      const Eigen::Vector3d dir = e / len;
      // Signed dihedral angle, e taken along t's own traversal: (n1 × n2)·ē > 0 where convex.
      const double beta = std::atan2(n1.cross(n2).dot(dir), n1.dot(n2));
      tensor[t] += (0.5 * beta * len) * dir * dir.transpose();
    }
  }
  std::vector<Eigen::Vector3d> centroid(nt);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (std::size_t t = 0; t < nt; ++t) {
    const auto& tg = mesh.triangles[t];
    centroid[t] = (mesh.vertices.row(tg[0]) + mesh.vertices.row(tg[1]) + mesh.vertices.row(tg[2]))
                      .transpose() /
                  3.0;
    lo = lo.cwiseMin(centroid[t]);
    hi = hi.cwiseMax(centroid[t]);
  }
  // Slots by Morton code (10 bits per axis over the centroids' box), ties by face index.
  std::vector<std::pair<std::uint32_t, std::uint32_t>> order(nt);
  const Eigen::Vector3d extent = (hi - lo).cwiseMax(Eigen::Vector3d::Constant(1e-300));
  for (std::size_t t = 0; t < nt; ++t) {
    std::uint32_t code = 0;
    std::array<std::uint32_t, 3> q{};
    for (int k = 0; k < 3; ++k)
      q[static_cast<std::size_t>(k)] = static_cast<std::uint32_t>(
          std::clamp((centroid[t](k) - lo(k)) / extent(k) * 1023.0, 0.0, 1023.0));
    for (int bit = 9; bit >= 0; --bit)
      for (int k = 0; k < 3; ++k)
        code = (code << 1) | ((q[static_cast<std::size_t>(k)] >> bit) & 1u);
    order[t] = {code, static_cast<std::uint32_t>(t)};
  }
  std::sort(order.begin(), order.end());
  slot_.resize(nt);
  for (std::size_t i = 0; i < nt; ++i) slot_[order[i].second] = static_cast<std::uint32_t>(i);
  faces_.resize(nt);
  for (std::size_t i = 0; i < nt; ++i) {
    const std::uint32_t t = order[i].second;
    Face& f = faces_[i];
    f.tensor = tensor[t];
    f.normal = mesh.face_normals.row(t).transpose();
    f.centroid = centroid[t];
    f.area = mesh.face_areas(t);
    for (std::size_t k = 0; k < 3; ++k)
      f.across[k] = mesh.across[t][k] == kNoFace ? kNoFace : slot_[mesh.across[t][k]];
  }
  vertex_tensor_.assign(mesh.num_vertices(), Eigen::Matrix3d::Zero());
  vertex_normal_.assign(mesh.num_vertices(), Eigen::Vector3d::Zero());
  done_.assign(mesh.num_vertices(), 0);
  seen_.assign(nt, 0);
}

void CurvatureField::compute(std::uint32_t v) {
  if (++stamp_ == 0) {  // stamp wrapped: clear the marks once every 4 billion vertices
    std::fill(seen_.begin(), seen_.end(), 0);
    stamp_ = 1;
  }
  const Eigen::Vector3d c = mesh_.vertices.row(v);
  const double r2 = radius_ * radius_;
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  Eigen::Vector3d nsum = Eigen::Vector3d::Zero();
  double area = 0;
  stack_.clear();
  for (std::uint32_t i = mesh_.vertex_face_offsets[v]; i < mesh_.vertex_face_offsets[v + 1]; ++i) {
    const std::uint32_t f = slot_[mesh_.vertex_faces[i]];
    seen_[f] = stamp_;
    stack_.push_back(f);
  }
  // Depth-first flood over edge-adjacent faces whose centroid is inside the ball.
  while (!stack_.empty()) {
    const Face& face = faces_[stack_.back()];
    stack_.pop_back();
    sum += face.tensor;
    area += face.area;
    nsum += face.area * face.normal;
    for (std::uint32_t g : face.across) {
      if (g == kNoFace || seen_[g] == stamp_) continue;
      seen_[g] = stamp_;
      if ((faces_[g].centroid - c).squaredNorm() <= r2) stack_.push_back(g);
    }
  }
  vertex_tensor_[v] = area > 0 ? Eigen::Matrix3d(sum / area) : Eigen::Matrix3d::Zero();
  const double len = nsum.norm();
  vertex_normal_[v] = len > 0 ? Eigen::Vector3d(nsum / len) : Eigen::Vector3d::Zero();
  done_[v] = 1;
  ++computed_count_;
}

void CurvatureField::prepare_all() {
  // Vertices by the slot of their first face (Morton order): consecutive floods overlap in memory.
  std::vector<std::pair<std::uint32_t, std::uint32_t>> order;
  order.reserve(done_.size());
  for (std::uint32_t v = 0; v < done_.size(); ++v)
    if (mesh_.vertex_face_offsets[v] < mesh_.vertex_face_offsets[v + 1])
      order.emplace_back(slot_[mesh_.vertex_faces[mesh_.vertex_face_offsets[v]]], v);
  std::sort(order.begin(), order.end());
  for (const auto& [s, v] : order) tensor(v);
}

void CurvatureField::prepare(const std::vector<std::uint32_t>& vertices) {
  for (std::uint32_t v : vertices) tensor(v);
}

void CurvatureField::prepare_triangles(const std::vector<std::uint32_t>& triangles) {
  for (std::uint32_t t : triangles)
    for (std::uint32_t v : mesh_.triangles.at(t)) tensor(v);
}

const Eigen::Matrix3d& CurvatureField::tensor(std::uint32_t v) {
  if (v >= done_.size())
    throw UsageError("curvature: vertex " + std::to_string(v) + " is out of range (the mesh has " +
                     std::to_string(done_.size()) + ")");
  if (!done_[v]) compute(v);
  return vertex_tensor_[v];
}

const Eigen::Vector3d& CurvatureField::normal(std::uint32_t v) {
  tensor(v);
  return vertex_normal_[v];
}

Eigen::Vector3d CurvatureField::normal_at(std::uint32_t t, const Eigen::Vector3d& w) {
  const auto& f = mesh_.triangles.at(t);
  const Eigen::Vector3d n = w(0) * normal(f[0]) + w(1) * normal(f[1]) + w(2) * normal(f[2]);
  const double len = n.norm();
  return len > 0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero();
}

Eigen::Matrix3d CurvatureField::tensor_at(std::uint32_t t, const Eigen::Vector3d& w) {
  const auto& f = mesh_.triangles.at(t);
  return w(0) * tensor(f[0]) + w(1) * tensor(f[1]) + w(2) * tensor(f[2]);
}

}  // namespace cagemark
