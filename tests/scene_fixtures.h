#pragma once
// Test scenes for tests/test_scene.cpp, bench_scene and bench_lod, built from tests/data with our
// own code: cages placed by similarities and baked into a multi-mesh GLB; merges into fewer meshes
// (what gltf-transform join/flatten and gltfpack do to vertices: each mesh's placement applied, the
// meshes' vertex and face lists concatenated in order); per-mesh attacks.
#include <filesystem>
#include <string>
#include <vector>

#include "attacks/attacks.h"
#include "core/file_io.h"
#include "formats/asset.h"
#include "mesh/mesh.h"

namespace cagemark::bench {

inline Cage load_cage(const std::string& path) {
  std::unique_ptr<Asset> a = read_asset(path);
  Cage c = a->meshes.at(0).cage;
  resolve_default_scheme(c);
  return c;
}

/// Every mesh of an asset, each placement applied (one cage per placement).
inline std::vector<Cage> placed_meshes(const Asset& a) {
  std::vector<Cage> out;
  for (const AssetMesh& m : a.meshes) {
    if (m.placements.empty()) {
      out.push_back(m.cage);
      continue;
    }
    for (const Eigen::Matrix4d& w : m.placements) {
      Cage c = m.cage;
      const Eigen::Matrix3d A = w.topLeftCorner<3, 3>();
      c.positions =
          (m.cage.positions * A.transpose()).rowwise() + w.topRightCorner<3, 1>().transpose();
      out.push_back(std::move(c));
    }
  }
  return out;
}

/// Meshes concatenated in order into one (vertex and face lists appended; tags dropped).
inline Cage merge(const std::vector<Cage>& parts, const std::string& name) {
  Cage out;
  out.name = name;
  std::size_t n = 0;
  for (const Cage& c : parts) n += c.num_vertices();
  out.positions.resize(static_cast<Eigen::Index>(n), 3);
  std::size_t o = 0;
  for (const Cage& c : parts) {
    out.positions.middleRows(static_cast<Eigen::Index>(o), c.positions.rows()) = c.positions;
    for (std::uint32_t s : c.topology.face_sizes) out.topology.face_sizes.push_back(s);
    for (std::uint32_t v : c.topology.face_vertices)
      out.topology.face_vertices.push_back(static_cast<std::uint32_t>(v + o));
    o += c.num_vertices();
  }
  out.topology.num_vertices = n;
  return out;
}

/// Consecutive groups of `per_group` meshes merged.
inline std::vector<Cage> merge_groups(const std::vector<Cage>& meshes, std::size_t per_group) {
  std::vector<Cage> out;
  for (std::size_t i = 0; i < meshes.size(); i += per_group) {
    std::vector<Cage> g(
        meshes.begin() + static_cast<std::ptrdiff_t>(i),
        meshes.begin() + static_cast<std::ptrdiff_t>(std::min(meshes.size(), i + per_group)));
    out.push_back(merge(g, "merged " + std::to_string(out.size())));
  }
  return out;
}

inline void write_scene(const std::vector<Cage>& cages, const std::string& path) {
  std::filesystem::create_directories(std::filesystem::path(path).parent_path());
  for (const WrittenFile& w : serialize_asset(cages, AssetFormat::Glb, path))
    write_file_atomic(w.path, w.bytes);
}

inline Cage moved(const Cage& c, const Similarity& s) {
  Cage out = c;
  out.positions = s.apply(c.positions);
  return out;
}

inline std::size_t triangles(const Topology& t) {
  std::size_t n = 0;
  for (std::uint32_t s : t.face_sizes) n += s >= 3 ? s - 2 : 0;
  return n;
}

}  // namespace cagemark::bench
