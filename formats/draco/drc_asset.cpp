// The .drc asset: one Draco mesh = one cage. The stream bytes are kept and decoded again on
// write, so everything the pipeline put into it (attributes, metadata, method, bits) goes back
// out; only the positions change.
#include <filesystem>

#include "core/error.h"
#include "formats/draco/draco_codec.h"
#include "formats/draco/drc.h"
#include "formats/gltf/weld.h"

namespace cagemark::detail {

namespace {

class DrcAsset final : public Asset {
 public:
  DrcAsset(const std::string& path, const std::string& bytes) : bytes_(bytes) {
    format = AssetFormat::Drc;
    source_path = path;
    const std::string what = "'" + path + "'";
    std::unique_ptr<draco::Mesh> mesh = decode_draco_mesh(bytes_, what);
    settings_ = read_draco_settings(bytes_);
    const Positions pts = draco_point_positions(*mesh);
    if (!pts.allFinite())  // hostile input: NaN would poison welding
      throw InputError(what +
                       " has a non-finite (NaN or Inf) point position; every coordinate must be a "
                       "finite number");
    PositionWelder welder;
    std::vector<std::uint32_t> welded(static_cast<std::size_t>(pts.rows()));
    for (Eigen::Index i = 0; i < pts.rows(); ++i)
      welded[static_cast<std::size_t>(i)] = welder.add(pts(i, 0), pts(i, 1), pts(i, 2));
    Topology faces;
    faces.num_vertices = welder.size();
    std::vector<std::uint32_t> corner_points;
    if (!draco_polygons(*mesh, welded, faces, corner_points)) {
      for (draco::FaceIndex f(0); f < mesh->num_faces(); ++f) {
        const draco::Mesh::Face& face = mesh->face(f);
        faces.face_sizes.push_back(3);
        for (int c = 0; c < 3; ++c) {
          faces.face_vertices.push_back(welded[face[c].value()]);
          corner_points.push_back(face[c].value());
        }
      }
    }
    FaceCollector collect;
    std::size_t off = 0;
    std::vector<std::uint64_t> src;
    for (std::uint32_t n : faces.face_sizes) {
      src.assign(corner_points.begin() + static_cast<std::ptrdiff_t>(off),
                 corner_points.begin() + static_cast<std::ptrdiff_t>(off + n));
      collect.add(faces.face_vertices.data() + off, src.data(), n);
      off += n;
    }
    FinishedCage fc = finish_cage(collect, welder);
    Cage cage;
    cage.name = std::filesystem::path(path).stem().string();
    cage.topology = std::move(fc.topology);
    cage.positions = std::move(fc.positions);
    coincident_ = std::move(fc.coincident);
    vertex_of_point_.resize(welded.size());
    for (std::size_t i = 0; i < welded.size(); ++i)
      vertex_of_point_[i] = fc.cage_vertex(i, welded[i]);
    AssetMesh m;
    m.label = "mesh '" + cage.name + "'";
    m.where = {{"mesh_index", 0}, {"mesh_name", cage.name}};
    m.cage = std::move(cage);
    meshes.push_back(std::move(m));
  }

  std::vector<WrittenFile> write(const std::string& output, const std::vector<Positions>& positions,
                                 const AssetWriteOptions& options) const override {
    const bool moved = !positions.empty() && positions[0].rows() > 0;
    const int bits = options.no_draco ? 0 : options.draco_bits_for(0);
    if (!moved && bits == 0 && !options.no_draco) return {{output, bytes_}};
    std::unique_ptr<draco::Mesh> mesh = decode_draco_mesh(bytes_, "'" + source_path + "'");
    if (moved) {
      Positions p = positions[0];
      if (static_cast<std::size_t>(p.rows()) != meshes[0].cage.num_vertices())
        throw UsageError("Draco write-back: " + std::to_string(p.rows()) +
                         " positions for a cage of " +
                         std::to_string(meshes[0].cage.num_vertices()) + " vertices");
      unify_coincident(p, coincident_);
      Positions pts = draco_point_positions(*mesh);
      for (std::size_t i = 0; i < vertex_of_point_.size(); ++i)
        if (vertex_of_point_[i] != kNoVertex)
          pts.row(static_cast<Eigen::Index>(i)) = p.row(vertex_of_point_[i]);
      set_draco_point_positions(*mesh, pts);
    }
    DracoSettings s = settings_;
    if (options.no_draco) s.bits.erase(s.position_id);
    std::string out = encode_draco_mesh(*mesh, s, bits);
    if (options.notes) {
      const std::unique_ptr<draco::Mesh> back = decode_draco_mesh(out, "'" + output + "'");
      (*options.notes)["0"]["draco"] = {
          {"position_bits", bits > 0 ? bits : settings_.position_bits()},
          {"points_in", mesh->num_points()},
          {"points_out", back->num_points()}};
    }
    return {{output, std::move(out)}};
  }

 private:
  std::string bytes_;
  DracoSettings settings_;
  std::vector<std::uint32_t> vertex_of_point_;  ///< cage vertex of each Draco point (or kNoVertex)
  std::vector<std::vector<std::uint32_t>> coincident_;  ///< split bow-ties
};

}  // namespace

std::unique_ptr<Asset> read_drc_asset(const std::string& path, const std::string& bytes) {
  return std::make_unique<DrcAsset>(path, bytes);
}

std::string serialize_drc(const std::vector<Cage>& cages) {
  if (cages.size() != 1)
    throw UsageError("a .drc file holds one mesh; the asset has " + std::to_string(cages.size()) +
                     " cages (write it as glTF or USDA instead)");
  const Cage& c = cages[0];
  std::vector<std::array<std::uint32_t, 3>> tris;
  std::vector<std::uint8_t> added;
  bool polygons = false;
  std::size_t off = 0;
  for (std::uint32_t n : c.topology.face_sizes) {
    const std::uint32_t* v = c.topology.face_vertices.data() + off;
    polygons = polygons || n > 3;
    // Fan from v0: triangle j = (v0, v[j+1], v[j+2]); the edge opposite corner 1 is a diagonal
    // except in the last triangle, the edge opposite corner 2 except in the first.
    for (std::uint32_t j = 0; j + 2 < n; ++j) {
      tris.push_back({v[0], v[j + 1], v[j + 2]});
      added.insert(added.end(),
                   {0, static_cast<std::uint8_t>(j + 3 < n), static_cast<std::uint8_t>(j > 0)});
    }
    off += n;
  }
  std::unique_ptr<draco::Mesh> mesh =
      make_draco_mesh(c.positions, tris, polygons ? &added : nullptr);
  DracoSettings lossless;
  return encode_draco_mesh(*mesh, lossless, 0);
}

}  // namespace cagemark::detail
