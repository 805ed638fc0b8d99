// A .usda layer as an Asset: which Mesh prims are cages, the messages for those that are not,
// and the write-back that touches only the bytes of changed `points` numbers.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>

#include "core/error.h"
#include "core/limits.h"
#include "core/text.h"
#include "formats/text/text_scan.h"
#include "formats/usd/usda.h"
#include "formats/usd/usda_lexer.h"
#include "formats/usd/usda_mesh.h"
#include "formats/usd/usda_scan.h"

namespace cagemark {

namespace {

constexpr const char* kFlatten =
    "flatten the stage first, e.g. `usdcat --flatten in.usda -o flat.usda`";

// Bit identity on purpose (-0.0 and NaN payloads are kept as written), not value equality.
bool same_bits(double a, double b) {
  return std::memcmp(&a, &b, sizeof a) == 0;  // NOLINT(bugprone-suspicious-memory-comparison)
}

}  // namespace

UsdaDocument parse_usda(const std::string& bytes, const std::string& name) {
  const std::string label = detail::source_label(name, "USDA");
  usd::LayerScan scan = usd::scan_layer(bytes, label);
  check_mesh_limit(label, scan.meshes.size());
  UsdaDocument doc;
  doc.source = bytes;
  doc.name = name;
  doc.arcs = std::move(scan.arcs);
  doc.sublayers = std::move(scan.sublayers);
  doc.asset_arcs = std::move(scan.asset_arcs);
  for (const usd::RawMesh& raw : scan.meshes) {
    UsdaMesh m;
    m.path = raw.path;
    m.line = raw.line;
    m.specifier = usd::specifier_name(raw.specifier);
    for (const std::string& r : raw.hidden) m.unmarkable += (m.unmarkable.empty() ? "" : "; ") + r;
    m.composed = !raw.hidden.empty();
    const std::string missing = usd::missing_geometry(raw);
    if (raw.hidden.empty()) {
      // A plain mesh: broken geometry is an error of the file, not a reason to skip it.
      if (!missing.empty()) {
        m.unmarkable = missing;
      } else {
        m.cage = usd::build_cage(raw, label, m.left_handed);
        m.has_cage = true;
        m.slots = raw.points.slots;
      }
    } else if (missing.empty()) {
      // Composed meshes are parsed as far as they go (e.g. for `inspect`), never marked.
      try {
        m.cage = usd::build_cage(raw, label, m.left_handed);
        m.has_cage = true;
        m.slots = raw.points.slots;
      } catch (const InputError&) {
        m.has_cage = false;
      }
    }
    doc.meshes.push_back(std::move(m));
  }
  return doc;
}

UsdaAsset::UsdaAsset(UsdaDocument doc) : doc_(std::move(doc)) {
  format = AssetFormat::Usda;
  bool composed = false;
  for (std::size_t i = 0; i < doc_.meshes.size(); ++i) {
    const UsdaMesh& m = doc_.meshes[i];
    if (!m.unmarkable.empty()) {
      refused.push_back(m.path + " (line " + std::to_string(m.line) + "): " + m.unmarkable);
      notes.push_back(m.path + " (line " + std::to_string(m.line) + ", " + m.specifier +
                      " Mesh): not marked: " + m.unmarkable);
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
  const std::string label = detail::source_label(doc_.name, "USDA");
  if (!refused.empty())
    detail::fail(label, "no Mesh prim of this layer can be marked: " + list_some(refused) +
                            (composed ? std::string("; ") + kFlatten : std::string()));
  std::string why = "the layer defines no Mesh prim, so it holds no cage to mark";
  if (!doc_.arcs.empty())
    why += "; its prims get their content through composition arcs (" + list_some(doc_.arcs) +
           "): " + kFlatten;
  else if (!doc_.sublayers.empty())
    why += "; it has subLayers (" + list_some(doc_.sublayers) + "): " + kFlatten;
  detail::fail(label, why);
}

std::vector<WrittenFile> UsdaAsset::write(const std::string& output,
                                          const std::vector<Positions>& positions,
                                          const AssetWriteOptions&) const {
  std::vector<Positions> per_mesh(marked_.size());
  for (std::size_t i = 0; i < marked_.size() && i < positions.size(); ++i)
    per_mesh[i] = positions[i];
  return {{output, rewrite_usda_points(doc_, marked_, per_mesh)}};
}

std::string rewrite_usda_points(const UsdaDocument& doc, const std::vector<std::size_t>& mesh_index,
                                const std::vector<Positions>& positions) {
  if (mesh_index.size() != positions.size())
    throw UsageError("rewrite_usda_points: " + std::to_string(positions.size()) +
                     " position sets given for " + std::to_string(mesh_index.size()) + " meshes");
  struct Edit {
    std::size_t offset, length;
    std::string text;
  };
  std::vector<Edit> edits;
  for (std::size_t k = 0; k < mesh_index.size(); ++k) {
    const Positions& p = positions[k];
    if (p.rows() == 0) continue;
    if (mesh_index[k] >= doc.meshes.size() || !doc.meshes[mesh_index[k]].has_cage)
      throw UsageError("rewrite_usda_points: mesh " + std::to_string(mesh_index[k]) +
                       " has no cage to rewrite");
    const UsdaMesh& m = doc.meshes[mesh_index[k]];
    const std::size_t nv = m.cage.num_vertices();
    if (static_cast<std::size_t>(p.rows()) != nv || m.slots.size() != 3 * nv)
      throw UsageError("rewrite_usda_points: " + std::to_string(p.rows()) +
                       " positions given for " + m.path + ", which has " + std::to_string(nv) +
                       " points; one row per point is needed");
    for (std::size_t s = 0; s < m.slots.size(); ++s) {
      const auto row = static_cast<Eigen::Index>(s / 3);
      const int col = static_cast<int>(s % 3);
      const double v = p(row, col);
      const bool is_float = m.slots[s].type == ScalarType::Float32;
      if (!std::isfinite(v) || (is_float && std::abs(v) > std::numeric_limits<float>::max()))
        throw UsageError("rewrite_usda_points: point " + std::to_string(row) + " of " + m.path +
                         " has a coordinate that is not a finite " +
                         (is_float ? "float" : "double"));
      // What USD will hold; an unchanged stored value keeps its original text.
      const double stored = is_float ? static_cast<double>(static_cast<float>(v)) : v;
      if (same_bits(stored, m.cage.positions(row, col))) continue;
      Edit e{m.slots[s].offset, m.slots[s].length, {}};
      usd::append_number(e.text, stored, m.slots[s].type == ScalarType::Float32);
      edits.push_back(std::move(e));
    }
  }
  std::sort(edits.begin(), edits.end(),
            [](const Edit& a, const Edit& b) { return a.offset < b.offset; });
  const std::string& src = doc.source;
  std::string out;
  out.reserve(src.size() + src.size() / 8);
  std::size_t copied = 0;
  for (const Edit& e : edits) {
    if (e.offset < copied || e.offset + e.length > src.size())
      throw InternalError("rewrite_usda_points: overlapping or out-of-range coordinate slots");
    out.append(src, copied, e.offset - copied);
    out += e.text;
    copied = e.offset + e.length;
  }
  out.append(src, copied, std::string::npos);
  return out;
}

std::unique_ptr<Asset> read_usda_asset(const std::string& bytes, const std::string& path) {
  auto a = std::make_unique<UsdaAsset>(
      parse_usda(bytes, std::filesystem::path(path).filename().string()));
  a->source_path = path;
  return a;
}

}  // namespace cagemark
