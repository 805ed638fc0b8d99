#include "spectral/laplacian.h"

#include <cmath>
#include <numeric>
#include <string>

#include "core/error.h"
#include "mesh/mesh.h"

namespace cagemark {

namespace {

void check_indices(const Topology& t) {
  for (std::size_t i = 0; i < t.face_vertices.size(); ++i)
    if (t.face_vertices[i] >= t.num_vertices)
      throw InputError("face index list entry " + std::to_string(i) + " references vertex " +
                       std::to_string(t.face_vertices[i]) + " but the cage has only " +
                       std::to_string(t.num_vertices) + " vertices (0-based)");
}

std::uint32_t find_root(std::vector<std::uint32_t>& parent, std::uint32_t x) {
  while (parent[x] != x) x = parent[x] = parent[parent[x]];
  return x;
}

}  // namespace

Eigen::SparseMatrix<double> laplacian(const Topology& t) {
  check_indices(t);
  const auto edges = unique_edges(t);
  const auto n = static_cast<Eigen::Index>(t.num_vertices);
  // The paper's D counts edges at a vertex (its valence), so each unique edge adds 1 to both
  // endpoints' diagonal and −1 off the diagonal: rows sum to zero, L·1 = 0 exactly.
  std::vector<Eigen::Triplet<double>> triplets;
  triplets.reserve(4 * edges.size());
  for (const auto& [a, b] : edges) {
    triplets.emplace_back(a, b, -1.0);
    triplets.emplace_back(b, a, -1.0);
    triplets.emplace_back(a, a, 1.0);
    triplets.emplace_back(b, b, 1.0);
  }
  Eigen::SparseMatrix<double> L(n, n);
  L.setFromTriplets(triplets.begin(), triplets.end());
  L.makeCompressed();
  return L;
}

Components component_labels(const Topology& t) {
  check_indices(t);
  std::vector<std::uint32_t> parent(t.num_vertices);
  std::iota(parent.begin(), parent.end(), 0u);
  for (const auto& [a, b] : unique_edges(t)) {
    const std::uint32_t ra = find_root(parent, a), rb = find_root(parent, b);
    // Keep the smaller index as root so that labels follow each component's smallest vertex.
    if (ra < rb)
      parent[rb] = ra;
    else if (rb < ra)
      parent[ra] = rb;
  }
  Components c;
  c.label.assign(t.num_vertices, 0);
  std::vector<std::uint32_t> label_of_root(t.num_vertices, UINT32_MAX);
  for (std::uint32_t v = 0; v < t.num_vertices; ++v) {
    const std::uint32_t r = find_root(parent, v);
    if (label_of_root[r] == UINT32_MAX) label_of_root[r] = static_cast<std::uint32_t>(c.count++);
    c.label[v] = label_of_root[r];
  }
  return c;
}

Eigen::MatrixXd null_space_basis(const Components& components) {
  const auto n = static_cast<Eigen::Index>(components.label.size());
  std::vector<double> size(components.count, 0.0);
  for (std::uint32_t l : components.label) size[l] += 1.0;
  Eigen::MatrixXd z = Eigen::MatrixXd::Zero(n, static_cast<Eigen::Index>(components.count));
  for (Eigen::Index v = 0; v < n; ++v) {
    const std::uint32_t l = components.label[static_cast<std::size_t>(v)];
    z(v, l) = 1.0 / std::sqrt(size[l]);
  }
  return z;
}

}  // namespace cagemark
