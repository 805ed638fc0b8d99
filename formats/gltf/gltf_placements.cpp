#include "formats/gltf/gltf_placements.h"

#include <Eigen/Geometry>

namespace cagemark::gltf {

namespace {

/// A node's local matrix: `matrix` when given, else T · R · S (glTF 2.0, 5.25).
Eigen::Matrix4d local_matrix(const tinygltf::Node& n) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  if (n.matrix.size() == 16) {
    for (std::size_t c = 0; c < 4; ++c)
      for (std::size_t r = 0; r < 4; ++r)
        m(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) =
            n.matrix[4 * c + r];  // column-major
    return m;
  }
  if (n.scale.size() == 3)
    m.topLeftCorner<3, 3>() = Eigen::Vector3d(n.scale[0], n.scale[1], n.scale[2]).asDiagonal();
  if (n.rotation.size() == 4) {
    const Eigen::Quaterniond q(n.rotation[3], n.rotation[0], n.rotation[1],
                               n.rotation[2]);  // x, y, z, w
    m.topLeftCorner<3, 3>() = q.normalized().toRotationMatrix() * m.topLeftCorner<3, 3>();
  }
  if (n.translation.size() == 3)
    m.topRightCorner<3, 1>() =
        Eigen::Vector3d(n.translation[0], n.translation[1], n.translation[2]);
  return m;
}

void visit(const tinygltf::Model& m, int node, const Eigen::Matrix4d& parent,
           std::vector<char>& on_path, std::vector<std::vector<Eigen::Matrix4d>>& out) {
  if (node < 0 || static_cast<std::size_t>(node) >= m.nodes.size() ||
      on_path[static_cast<std::size_t>(node)])
    return;
  const tinygltf::Node& n = m.nodes[static_cast<std::size_t>(node)];
  const Eigen::Matrix4d world = parent * local_matrix(n);
  if (n.mesh >= 0 && static_cast<std::size_t>(n.mesh) < out.size())
    out[static_cast<std::size_t>(n.mesh)].push_back(world);
  on_path[static_cast<std::size_t>(node)] = 1;
  for (int c : n.children) visit(m, c, world, on_path, out);
  on_path[static_cast<std::size_t>(node)] = 0;
}

}  // namespace

std::vector<std::vector<Eigen::Matrix4d>> mesh_placements(const tinygltf::Model& m) {
  std::vector<std::vector<Eigen::Matrix4d>> out(m.meshes.size());
  std::vector<char> on_path(m.nodes.size(), 0);
  std::vector<int> roots;
  if (m.defaultScene >= 0 && static_cast<std::size_t>(m.defaultScene) < m.scenes.size()) {
    roots = m.scenes[static_cast<std::size_t>(m.defaultScene)].nodes;
  } else if (!m.scenes.empty()) {
    for (const auto& s : m.scenes) roots.insert(roots.end(), s.nodes.begin(), s.nodes.end());
  } else {
    std::vector<char> child(m.nodes.size(), 0);
    for (const auto& n : m.nodes)
      for (int c : n.children)
        if (c >= 0 && static_cast<std::size_t>(c) < child.size())
          child[static_cast<std::size_t>(c)] = 1;
    for (std::size_t i = 0; i < m.nodes.size(); ++i)
      if (!child[i]) roots.push_back(static_cast<int>(i));
  }
  for (int r : roots) visit(m, r, Eigen::Matrix4d::Identity(), on_path, out);
  return out;
}

}  // namespace cagemark::gltf
