// A crate layer as an Asset: which Mesh prims are cages, the refusal message when none is, and
// the in-place write of marked points (crate.h).
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>

#include "core/error.h"
#include "core/text.h"
#include "formats/text/text_scan.h"
#include "formats/usd/crate.h"

namespace cagemark {

namespace {

/// Writes `v` into out[at] as the array's scalar type; true when the stored bytes changed.
void put(std::string& out, std::uint64_t at, ScalarType t, double v) {
  if (t == ScalarType::Float32) {
    const float f = static_cast<float>(v);
    std::memcpy(&out[static_cast<std::size_t>(at)], &f, 4);
  } else {
    std::memcpy(&out[static_cast<std::size_t>(at)], &v, 8);
  }
}

double stored(ScalarType t, double v) {
  return t == ScalarType::Float32 ? static_cast<double>(static_cast<float>(v)) : v;
}

}  // namespace

std::string rewrite_crate_points(const CrateDocument& doc,
                                 const std::vector<std::size_t>& mesh_index,
                                 const std::vector<Positions>& positions) {
  if (mesh_index.size() != positions.size())
    throw UsageError("rewrite_crate_points: " + std::to_string(positions.size()) +
                     " position sets given for " + std::to_string(mesh_index.size()) + " meshes");
  std::string out = doc.source;
  for (std::size_t k = 0; k < mesh_index.size(); ++k) {
    const Positions& p = positions[k];
    if (p.rows() == 0) continue;
    if (mesh_index[k] >= doc.meshes.size() || !doc.meshes[mesh_index[k]].has_cage)
      throw UsageError("rewrite_crate_points: mesh " + std::to_string(mesh_index[k]) +
                       " has no cage to rewrite");
    const CrateMesh& m = doc.meshes[mesh_index[k]];
    const std::size_t nv = m.cage.num_vertices();
    if (static_cast<std::size_t>(p.rows()) != nv)
      throw UsageError("rewrite_crate_points: " + std::to_string(p.rows()) +
                       " positions given for " + m.path + ", which has " + std::to_string(nv) +
                       " points; one row per point is needed");
    const ScalarType t = m.points.at(0).type;
    for (std::size_t s = 0; s < 3 * nv; ++s) {
      const double v = p(static_cast<Eigen::Index>(s / 3), static_cast<int>(s % 3));
      if (!std::isfinite(v) ||
          (t == ScalarType::Float32 && std::abs(v) > std::numeric_limits<float>::max()))
        throw UsageError("rewrite_crate_points: point " + std::to_string(s / 3) + " of " + m.path +
                         " has a coordinate that is not a finite " +
                         (t == ScalarType::Float32 ? "float" : "double"));
    }
    // The cage's array gets the new values; every other sample the same displacement.
    const std::size_t width = t == ScalarType::Float32 ? 4 : 8;
    for (const CratePointArray& a : m.points) {
      for (std::size_t s = 0; s < 3 * nv; ++s) {
        const double now = stored(t, p(static_cast<Eigen::Index>(s / 3), static_cast<int>(s % 3)));
        const double base = m.points[0].values[s];
        const double v = &a == &m.points[0] ? now : stored(t, a.values[s] + (now - base));
        // Unchanged means the same bytes (a -0.0 or NaN payload kept as written), not equal values.
        // NOLINTNEXTLINE(bugprone-suspicious-memory-comparison)
        if (std::memcmp(&v, &a.values[s], sizeof v) == 0) continue;
        if (!std::isfinite(v))
          throw UsageError("rewrite_crate_points: a moved time sample of " + m.path +
                           " is not finite");
        const std::uint64_t at = a.offset + s * width;
        if (at + width > out.size())
          throw InternalError("rewrite_crate_points: a point array leaves the layer");
        put(out, at, t, v);
      }
    }
  }
  return out;
}

std::vector<std::string> describe_crate(const CrateDocument& doc, const std::string& prefix) {
  std::vector<std::string> out{prefix + (prefix.empty() ? "" : " ") + "crate layer version " +
                               doc.version};
  for (const CrateMesh& m : doc.meshes) {
    const std::string at = prefix + m.path;
    if (!m.xform_ops.empty()) {
      std::string ops;
      for (const std::string& op : m.xform_ops) ops += (ops.empty() ? "" : "; ") + op;
      out.push_back(at + ": xformOps " + ops +
                    " (not applied: the cage is in the mesh's own space)");
    }
    if (m.animated && m.unmarkable.empty())
      out.push_back(at + ": points has " +
                    std::to_string(m.points.size() - (m.points[0].is_default ? 1 : 0)) +
                    " time samples; each is moved by the cage's displacement");
    if (!m.unmarkable.empty())
      out.push_back(at + " (" + m.specifier + " Mesh, " + m.tags + ", " +
                    std::to_string(m.points_count) + " points, " + std::to_string(m.faces_count) +
                    " faces): not marked: " + m.unmarkable);
  }
  return out;
}

CrateAsset::CrateAsset(CrateDocument doc) : doc_(std::move(doc)) {
  format = AssetFormat::Usdc;
  notes = describe_crate(doc_, "");
  bool composed = false;
  for (std::size_t i = 0; i < doc_.meshes.size(); ++i) {
    const CrateMesh& m = doc_.meshes[i];
    if (!m.unmarkable.empty() || !m.has_cage) {
      refused.push_back(m.path + ": " + (m.unmarkable.empty() ? "no valid cage" : m.unmarkable));
      composed = composed || m.composed;
      continue;
    }
    AssetMesh a;
    a.cage = m.cage;
    a.label = m.path;
    a.where = {{"prim_path", m.path}};
    meshes.push_back(std::move(a));
    marked_.push_back(i);
  }
  if (!meshes.empty()) return;
  const std::string label = detail::source_label(doc_.name, "USD crate");
  if (!refused.empty())
    detail::fail(label,
                 "no Mesh prim of this layer can be marked: " + list_some(refused) +
                     (composed ? "; point cagemark at the layer stack's top layer, or flatten the "
                                 "stage first (`usdcat --flatten`)"
                               : ""));
  detail::fail(label, "the layer defines no Mesh prim, so it holds no cage to mark" +
                          (doc_.arcs.empty() && doc_.sublayers.empty()
                               ? std::string()
                               : "; it composes other layers (" +
                                     list_some(doc_.arcs.empty() ? doc_.sublayers : doc_.arcs) +
                                     "): point cagemark at it as a layer stack or flatten it"));
}

std::vector<WrittenFile> CrateAsset::write(const std::string& output,
                                           const std::vector<Positions>& positions,
                                           const AssetWriteOptions&) const {
  std::vector<Positions> per_mesh(marked_.size());
  for (std::size_t i = 0; i < marked_.size() && i < positions.size(); ++i)
    per_mesh[i] = positions[i];
  return {{output, rewrite_crate_points(doc_, marked_, per_mesh)}};
}

std::unique_ptr<Asset> read_crate_asset(const std::string& bytes, const std::string& path) {
  auto a = std::make_unique<CrateAsset>(
      parse_crate(bytes, std::filesystem::path(path).filename().string()));
  a->source_path = path;
  return a;
}

}  // namespace cagemark
