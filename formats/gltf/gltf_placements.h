#pragma once
/// \file gltf_placements.h
/// Internal to formats/gltf: where the scene draws each mesh (world matrices of the nodes that
/// reference it), so that a suspect's meshes can be put back in one frame.
#include <Eigen/Core>
#include <vector>

#include "formats/gltf/tinygltf.h"

namespace cagemark::gltf {

/// Per glTF mesh: the world matrix of every node drawing it, in depth-first scene order (the
/// default scene, else every scene, else every root node). Node cycles and references out of
/// range are not followed.
std::vector<std::vector<Eigen::Matrix4d>> mesh_placements(const tinygltf::Model& m);

}  // namespace cagemark::gltf
