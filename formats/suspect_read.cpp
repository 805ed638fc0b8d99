#include "formats/suspect_read.h"

#include <filesystem>

#include "core/error.h"
#include "core/file_io.h"
#include "core/limits.h"
#include "formats/cage_io.h"
#include "formats/gltf/weld.h"
#include "formats/parsed_cage.h"
#include "mesh/mesh.h"

namespace cagemark {

namespace {

/// A welded OBJ/OFF/PLY suspect: read only, never written.
class WeldedSuspect final : public Asset {
 public:
  WeldedSuspect(AssetFormat f, const std::string& path, Cage cage) {
    format = f;
    source_path = path;
    AssetMesh m;
    m.label = cage.name;
    m.where = nlohmann::json::object();
    m.cage = std::move(cage);
    meshes.push_back(std::move(m));
  }
  std::vector<WrittenFile> write(const std::string&, const std::vector<Positions>&,
                                 const AssetWriteOptions&) const override {
    throw InternalError("a welded suspect is read for verification only and cannot be written");
  }
};

Cage welded_cage(const Cage& parsed) {
  if (!parsed.positions.allFinite())
    throw InputError("a vertex has a non-finite (NaN or Inf) position");
  detail::PositionWelder welder;
  std::vector<std::uint32_t> welded(parsed.num_vertices());
  for (std::size_t i = 0; i < welded.size(); ++i) {
    const auto r = static_cast<Eigen::Index>(i);
    welded[i] = welder.add(parsed.positions(r, 0), parsed.positions(r, 1), parsed.positions(r, 2));
  }
  detail::FaceCollector faces;
  const Topology& t = parsed.topology;
  std::vector<std::uint32_t> v;
  std::vector<std::uint64_t> src;
  std::size_t off = 0;
  for (std::uint32_t n : t.face_sizes) {
    v.clear();
    src.clear();
    for (std::uint32_t k = 0; k < n; ++k) {
      const std::uint32_t p = t.face_vertices[off + k];
      if (p >= welded.size()) throw InputError("a face index is out of range");
      v.push_back(welded[p]);
      src.push_back(p);
    }
    faces.add(v.data(), src.data(), n);
    off += n;
  }
  detail::FinishedCage fc = detail::finish_cage(faces, welder);
  Cage c;
  c.name = parsed.name;
  c.topology = std::move(fc.topology);
  c.positions = std::move(fc.positions);
  validate_polygon_cage(c);
  return c;
}

/// Appends, to a valid OBJ/OFF/PLY suspect whose vertices split at seams (several vertices at
/// one position: a glTF's vertices written out by Blender or a converter), the same mesh welded
/// by exact position as a second mesh: the seam-split pieces are not the cage's pieces, the
/// welded ones are (a multi-mesh scene baked into one OBJ is matched piece by piece). The mesh
/// as read stays first, so an exact copy is still found by identity.
void add_welded_view(Asset& a) {
  if (!is_cage_format(a.format) || a.meshes.size() != 1) return;
  const Cage& c = a.meshes[0].cage;
  Cage w;
  try {
    w = welded_cage(c);
  } catch (const InputError&) {
    return;  // welding makes it invalid (three faces on an edge): the mesh as read only
  }
  if (w.num_vertices() == c.num_vertices()) return;
  AssetMesh m;
  m.label = a.meshes[0].label + " (welded by position)";
  m.where = nlohmann::json::object();
  m.cage = std::move(w);
  a.meshes.push_back(std::move(m));
}

}  // namespace

std::unique_ptr<Asset> read_suspect_asset(const std::string& path) {
  try {
    std::unique_ptr<Asset> a = read_asset(path);
    add_welded_view(*a);
    return a;
  } catch (const InputError& strict) {
    const std::string bytes = read_file(path, limits().max_file_bytes);
    AssetFormat f;
    try {
      f = asset_format_from_path(path, bytes.substr(0, 4096));
    } catch (const Error&) {
      throw strict;
    }
    if (!is_cage_format(f)) throw;
    const std::string name = std::filesystem::path(path).stem().string();
    try {
      detail::ParsedCage parsed = f == AssetFormat::Obj   ? detail::parse_obj(bytes, name)
                                  : f == AssetFormat::Off ? detail::parse_off(bytes, name)
                                                          : detail::parse_ply(bytes, name);
      if (parsed.cage.num_vertices() > limits().max_vertices ||
          parsed.cage.topology.num_faces() > limits().max_faces)
        throw strict;
      return std::make_unique<WeldedSuspect>(f, path, welded_cage(parsed.cage));
    } catch (const InputError&) {
      throw strict;  // not readable even welded: the strict reader's message says why
    }
  }
}

}  // namespace cagemark
