// glTF -> cages. One glTF mesh = one cage: the surface is what the primitives draw together,
// and glTF splits it wherever an attribute differs (UV seams, hard normals, materials), so
// vertices are welded by exact position across all primitives of the mesh.
#include <algorithm>
#include <cmath>
#include <filesystem>

#include "core/error.h"
#include "core/file_io.h"
#include "core/limits.h"
#include "formats/gltf/gltf.h"
#include "formats/gltf/gltf_accessor.h"
#include "formats/gltf/gltf_asset.h"
#include "formats/gltf/gltf_guard.h"
#include "formats/gltf/gltf_placements.h"
#include "formats/gltf/weld.h"

namespace cagemark::gltf {

namespace {

using detail::kNoVertex;

const char* mode_name(int mode) {
  switch (mode) {
    case 0:
      return "POINTS";
    case 1:
      return "LINES";
    case 2:
      return "LINE_LOOP";
    case 3:
      return "LINE_STRIP";
    case 4:
      return "TRIANGLES";
    case 5:
      return "TRIANGLE_STRIP";
    case 6:
      return "TRIANGLE_FAN";
    default:
      return "unknown";
  }
}

/// FB_ngon_encoding: a run of consecutive triangles with the same first index is one polygon
/// (anchor, the run's first second vertex, then each triangle's third vertex). We also demand
/// that the run chains as a fan (each triangle's second vertex is the previous one's third);
/// where it does not, a new polygon starts, so a malformed run never yields a bogus polygon.
void ngon_polygons(const std::vector<std::uint32_t>& idx,
                   std::vector<std::vector<std::uint32_t>>& out) {
  const std::size_t nt = idx.size() / 3;
  for (std::size_t t = 0; t < nt;) {
    std::vector<std::uint32_t> poly = {idx[3 * t], idx[3 * t + 1], idx[3 * t + 2]};
    std::size_t u = t + 1;
    while (u < nt && idx[3 * u] == poly[0] && idx[3 * u + 1] == poly.back()) {
      poly.push_back(idx[3 * u + 2]);
      ++u;
    }
    out.push_back(std::move(poly));
    t = u;
  }
}

/// The POSITION accessor's coordinates (x, y, z per vertex): VEC3 and finite (NaN would poison
/// welding), else an InputError naming `where`.
std::vector<double> primitive_positions(const tinygltf::Model& m, int accessor,
                                        const BufferBytes& bufs, const std::string& where) {
  const tinygltf::Accessor& pa = m.accessors.at(static_cast<std::size_t>(accessor));
  if (pa.type != TINYGLTF_TYPE_VEC3) throw InputError(where + ": POSITION must be a VEC3 accessor");
  std::vector<double> pos = read_accessor(m, accessor, bufs, true);
  for (std::size_t k = 0; k < pos.size(); ++k)  // hostile input: NaN would poison welding
    if (!std::isfinite(pos[k]))
      throw InputError(where + ": vertex " + std::to_string(k / 3) +
                       " has a non-finite POSITION (" + (std::isnan(pos[k]) ? "NaN" : "Inf") +
                       "); every coordinate must be a finite number");
  return pos;
}

/// The primitive's triangle indices (its index accessor, or 0..nv-1 without one), each checked
/// against the nv vertices, their count a multiple of 3.
std::vector<std::uint32_t> primitive_indices(const tinygltf::Model& m, const tinygltf::Primitive& p,
                                             const BufferBytes& bufs, std::size_t nv,
                                             const std::string& where) {
  std::vector<std::uint32_t> idx;
  if (p.indices >= 0) {
    const std::vector<double> raw = read_accessor(m, p.indices, bufs, false);
    idx.reserve(raw.size());
    for (double v : raw) {
      if (!(v >= 0 && v < static_cast<double>(nv)))
        throw InputError(where + ": index " + std::to_string(v) +
                         " is out of range (the primitive has " + std::to_string(nv) +
                         " vertices)");
      idx.push_back(static_cast<std::uint32_t>(v));
    }
  } else {
    for (std::size_t v = 0; v < nv; ++v) idx.push_back(static_cast<std::uint32_t>(v));
  }
  if (idx.size() % 3 != 0)
    throw InputError(where + " has " + std::to_string(idx.size()) +
                     " indices, not a multiple of 3 (TRIANGLES)");
  return idx;
}

}  // namespace

GltfAsset::GltfAsset(Document doc) : doc_(std::move(doc)) {
  format = doc_.binary ? AssetFormat::Glb : AssetFormat::Gltf;
  source_path = doc_.path;
  const tinygltf::Model& m = doc_.model;
  const BufferBytes bufs = model_buffers(m);
  const std::string file = "'" + doc_.path + "'";

  std::vector<std::vector<int>> nodes_of(m.meshes.size());
  for (std::size_t n = 0; n < m.nodes.size(); ++n)
    if (m.nodes[n].mesh >= 0 && static_cast<std::size_t>(m.nodes[n].mesh) < m.meshes.size())
      nodes_of[static_cast<std::size_t>(m.nodes[n].mesh)].push_back(static_cast<int>(n));
  std::vector<int> draco_user(m.bufferViews.size(), -1);
  const std::vector<std::vector<Eigen::Matrix4d>> placements = mesh_placements(m);

  for (std::size_t mi = 0; mi < m.meshes.size(); ++mi) {
    const tinygltf::Mesh& mesh = m.meshes[mi];
    const std::string mesh_label =
        "mesh " + std::to_string(mi) + (mesh.name.empty() ? "" : " '" + mesh.name + "'");
    detail::PositionWelder welder;
    detail::FaceCollector faces;
    const std::size_t first = prims_.size();
    std::vector<std::vector<std::uint32_t>> welded;
    for (std::size_t pi = 0; pi < mesh.primitives.size(); ++pi) {
      const tinygltf::Primitive& p = mesh.primitives[pi];
      const std::string where = mesh_label + " primitive " + std::to_string(pi) + " of " + file;
      PrimitivePart part;
      part.mesh = static_cast<int>(mi);
      part.primitive = static_cast<int>(pi);
      if (p.mode != TINYGLTF_MODE_TRIANGLES)
        throw InputError(where + " has mode " + std::to_string(p.mode) + " (" + mode_name(p.mode) +
                         "); cagemark reads cages from TRIANGLES primitives only — triangulate "
                         "the mesh first");
      const auto pos_it = p.attributes.find("POSITION");
      if (pos_it == p.attributes.end()) {  // nothing is drawn: not part of any surface
        prims_.push_back(std::move(part));
        welded.emplace_back();
        continue;
      }
      part.position_accessor = pos_it->second;
      part.indices_accessor = p.indices;
      const Json& pj = doc_.json["meshes"][mi]["primitives"][pi];
      const bool draco =
          pj.contains("extensions") && pj["extensions"].contains("KHR_draco_mesh_compression");
      if (draco) {
        part.draco_view = pj["extensions"]["KHR_draco_mesh_compression"].value("bufferView", -1);
        if (part.draco_view < 0 || static_cast<std::size_t>(part.draco_view) >= draco_user.size())
          throw InputError(where + ": its KHR_draco_mesh_compression names no valid buffer view");
        if (draco_user[static_cast<std::size_t>(part.draco_view)] >= 0)
          throw InputError(where +
                           " shares its Draco buffer view with another primitive; one Draco "
                           "stream per primitive is needed");
        draco_user[static_cast<std::size_t>(part.draco_view)] = static_cast<int>(prims_.size());
        if (m.accessors.at(static_cast<std::size_t>(part.position_accessor)).bufferView < 0)
          throw InputError(where +
                           ": its Draco data could not be decoded (a corrupt stream, a point "
                           "cloud, or attribute ids that do not match the stream)");
      }
      const std::vector<double> pos = primitive_positions(m, part.position_accessor, bufs, where);
      const std::size_t nv = m.accessors.at(static_cast<std::size_t>(part.position_accessor)).count;
      const std::vector<std::uint32_t> idx = primitive_indices(m, p, bufs, nv, where);
      std::vector<std::vector<std::uint32_t>> polys;
      const bool ngon = pj.contains("extensions") && pj["extensions"].contains("FB_ngon_encoding");
      if (ngon && !draco) {
        ngon_polygons(idx, polys);
      } else {
        for (std::size_t t = 0; t + 2 < idx.size(); t += 3)
          polys.push_back({idx[t], idx[t + 1], idx[t + 2]});
      }
      std::vector<std::uint32_t> w(nv, kNoVertex);
      std::vector<std::uint64_t> src;
      const std::uint64_t k = prims_.size();
      for (auto& poly : polys) {
        src.clear();
        for (auto& v : poly) {
          if (w[v] == kNoVertex) w[v] = welder.add(pos[3 * v], pos[3 * v + 1], pos[3 * v + 2]);
          src.push_back(k << 32 | v);
          v = w[v];
        }
        faces.add(poly.data(), src.data(), poly.size());
      }
      prims_.push_back(std::move(part));
      welded.push_back(std::move(w));
    }
    detail::FinishedCage fc = detail::finish_cage(faces, welder);
    if (fc.topology.num_faces() == 0) continue;  // no surface: not a cage
    for (std::size_t k = first; k < prims_.size(); ++k) {
      PrimitivePart& part = prims_[k];
      part.cage = static_cast<int>(meshes.size());
      part.cage_vertex.resize(welded[k - first].size());
      for (std::size_t v = 0; v < part.cage_vertex.size(); ++v)
        part.cage_vertex[v] =
            fc.cage_vertex(static_cast<std::uint64_t>(k) << 32 | v, welded[k - first][v]);
    }
    coincident_.push_back(std::move(fc.coincident));
    Cage cage;
    cage.topology = std::move(fc.topology);
    cage.positions = std::move(fc.positions);
    cage.name = mesh.name.empty() ? "mesh " + std::to_string(mi) : mesh.name;
    AssetMesh am;
    am.label = mesh_label;
    am.where = {{"mesh_index", mi}, {"mesh_name", mesh.name}, {"nodes", nodes_of[mi]}};
    am.cage = std::move(cage);
    am.placements = placements[mi];
    meshes.push_back(std::move(am));
  }
}

}  // namespace cagemark::gltf

namespace cagemark::detail {

std::unique_ptr<Asset> read_gltf_asset(const std::string& path, const std::string& bytes) {
  try {
    return std::make_unique<gltf::GltfAsset>(gltf::load_document(path, bytes));
  } catch (const nlohmann::json::exception& e) {
    throw InputError("'" + path + "' has malformed glTF JSON: " + e.what());
  } catch (const std::out_of_range& e) {
    throw InputError("'" + path + "' refers to a glTF object that does not exist (" + e.what() +
                     ")");
  } catch (const InputError& e) {
    // Accessor and buffer messages name the object; say which file it is in.
    if (std::string(e.what()).find(path) != std::string::npos) throw;
    throw InputError("'" + path + "': " + e.what());
  }
}

std::vector<std::string> gltf_references(const std::string& path) {
  const std::string bytes = read_file(path, limits().max_file_bytes);
  std::string text = bytes;
  if (bytes.size() >= 20 && bytes.compare(0, 4, "glTF") == 0) {
    std::uint32_t n = 0;
    for (int i = 3; i >= 0; --i)
      n = (n << 8) | static_cast<unsigned char>(bytes[12 + static_cast<std::size_t>(i)]);
    if (20 + static_cast<std::size_t>(n) > bytes.size())
      throw InputError("'" + path + "': truncated GLB");
    text = bytes.substr(20, n);
  }
  const gltf::Json j = gltf::parse_json_limited(text, "'" + path + "'");
  std::vector<std::string> out;
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  for (const char* list : {"buffers", "images"}) {
    if (!j.is_object() || !j.contains(list) || !j[list].is_array()) continue;
    for (const gltf::Json& item : j[list]) {
      if (!item.is_object() || !item.contains("uri") || !item["uri"].is_string()) continue;
      const std::string uri = item["uri"].get<std::string>();
      if (gltf::is_data_uri(uri) || uri.find(':') != std::string::npos) continue;
      const std::filesystem::path rel = gltf::uri_decode(uri);
      if (rel.is_absolute() || std::find(rel.begin(), rel.end(), "..") != rel.end()) continue;
      out.push_back((dir / rel).string());
    }
  }
  return out;
}

}  // namespace cagemark::detail
