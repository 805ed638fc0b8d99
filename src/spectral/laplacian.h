#pragma once
/// \file laplacian.h
/// The combinatorial (Bollobás) graph Laplacian of a cage's polygon edges, paper Section 3.1,
/// and the connected components that span its null space. Both depend on topology only.
#include <Eigen/SparseCore>
#include <cstdint>
#include <vector>

#include "mesh/cage.h"

namespace cagemark {

/// L = D − A over the unique undirected polygon edges (mesh.h unique_edges): #V by #V,
/// symmetric, column-major; L(i,i) = valence of vertex i (number of edges at i), L(i,j) = −1
/// when i and j share an edge, 0 otherwise. Isolated vertices give an all-zero row.
/// Throws InputError when a face references a vertex ≥ t.num_vertices.
Eigen::SparseMatrix<double> laplacian(const Topology& t);

/// Connected components of the edge graph (isolated vertices are components of their own).
struct Components {
  std::size_t count = 0;
  /// #V labels in [0, count), numbered in order of each component's smallest vertex index.
  std::vector<std::uint32_t> label;
};
Components component_labels(const Topology& t);

/// Orthonormal basis of the Laplacian's null space: #V by count, column c = the indicator of
/// component c divided by sqrt(size of component c). Exact, so solvers never have to find it.
Eigen::MatrixXd null_space_basis(const Components& components);

}  // namespace cagemark
