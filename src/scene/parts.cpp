#include "scene/parts.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

#include "core/error.h"
#include "mesh/mesh.h"

namespace cagemark {

namespace {

std::uint32_t find_root(std::vector<std::uint32_t>& up, std::uint32_t v) {
  while (up[v] != v) {
    up[v] = up[up[v]];
    v = up[v];
  }
  return v;
}

}  // namespace

std::vector<Part> split_parts(const Topology& t, const Positions& p) {
  if (static_cast<std::size_t>(p.rows()) != t.num_vertices)
    throw InputError("parts: " + std::to_string(p.rows()) + " positions for " +
                     std::to_string(t.num_vertices) + " vertices");
  const std::size_t nv = t.num_vertices;
  std::vector<std::uint32_t> up(nv);
  std::iota(up.begin(), up.end(), 0u);
  std::vector<char> used(nv, 0);
  std::size_t o = 0;
  for (const std::uint32_t n : t.face_sizes) {
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint32_t v = t.face_vertices.at(o + i);
      if (v >= nv)
        throw InputError("parts: a face lists vertex " + std::to_string(v) + " of " +
                         std::to_string(nv));
      used[v] = 1;
      const std::uint32_t a = find_root(up, t.face_vertices[o]), b = find_root(up, v);
      if (a != b) up[std::max(a, b)] = std::min(a, b);  // the lowest vertex stays the root
    }
    o += n;
  }
  // Piece of every used vertex, numbered in the order of their lowest vertex.
  std::vector<std::uint32_t> piece(nv, UINT32_MAX), local(nv, 0);
  std::vector<Part> parts;
  for (std::uint32_t v = 0; v < nv; ++v) {
    if (!used[v]) continue;
    const std::uint32_t r = find_root(up, v);
    if (piece[r] == UINT32_MAX) {
      piece[r] = static_cast<std::uint32_t>(parts.size());
      parts.emplace_back();
    }
    Part& part = parts[piece[r]];
    piece[v] = piece[r];
    local[v] = static_cast<std::uint32_t>(part.vertices.size());
    part.vertices.push_back(v);
  }
  o = 0;
  for (std::size_t f = 0; f < t.num_faces(); ++f) {
    const std::uint32_t n = t.face_sizes[f];
    if (n > 0) {
      Part& part = parts[piece[t.face_vertices[o]]];
      part.faces.push_back(static_cast<std::uint32_t>(f));
      part.topology.face_sizes.push_back(n);
      for (std::size_t i = 0; i < n; ++i)
        part.topology.face_vertices.push_back(local[t.face_vertices[o + i]]);
    }
    o += n;
  }
  for (Part& part : parts) {
    part.topology.num_vertices = part.vertices.size();
    part.positions.resize(static_cast<Eigen::Index>(part.vertices.size()), 3);
    for (std::size_t i = 0; i < part.vertices.size(); ++i)
      part.positions.row(static_cast<Eigen::Index>(i)) = p.row(part.vertices[i]);
  }
  return parts;
}

PartShape part_shape(const Topology& t, const Positions& p) {
  PartShape s;
  s.vertices = t.num_vertices;
  if (p.rows() == 0) return s;
  // Area and centroid over the fan triangulation (the signature uses the corner centroid split
  // for polygons; the two differ only for non-planar polygons, and only the ratio matters here).
  const Eigen::Vector3d origin = bounding_box(p).center();
  double area = 0;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& tri : fan_triangulate(t)) {
    const Eigen::Vector3d a = p.row(tri[0]).transpose() - origin,
                          b = p.row(tri[1]).transpose() - origin,
                          d = p.row(tri[2]).transpose() - origin;
    const double w = 0.5 * (b - a).cross(d - a).norm();
    area += w;
    c += w * (a + b + d) / 3.0;
  }
  s.area = area;
  const Eigen::Vector3d local = area > 0 ? Eigen::Vector3d(c / area)
                                         : Eigen::Vector3d(p.colwise().mean().transpose() - origin);
  s.centroid = local + origin;
  // Exact per triangle: the mean of |x|² over a triangle is (a·a + b·b + c·c + a·b + b·c + c·a)
  // / 6.
  double second = 0;
  for (const auto& tri : fan_triangulate(t)) {
    const Eigen::Vector3d a = p.row(tri[0]).transpose() - s.centroid,
                          b = p.row(tri[1]).transpose() - s.centroid,
                          d = p.row(tri[2]).transpose() - s.centroid;
    const double w = 0.5 * (b - a).cross(d - a).norm();
    second += w * (a.dot(a) + b.dot(b) + d.dot(d) + a.dot(b) + b.dot(d) + d.dot(a)) / 6.0;
  }
  s.rms_radius = area > 0 ? std::sqrt(second / area) : 0;
  s.radius = std::sqrt((p.rowwise() - s.centroid.transpose()).rowwise().squaredNorm().maxCoeff());
  try {
    s.signature = surface_signature(t, p);
    s.has_signature = true;
  } catch (const InputError&) {
    // No area or no extent: the piece is matched by its counts and position only.
  }
  return s;
}

}  // namespace cagemark
