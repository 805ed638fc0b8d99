// One USD layer, text or crate, behind one interface (usd_layer.h).
#include "formats/usd/usd_layer.h"

namespace cagemark::usd {

std::vector<LayerMesh> UsdLayer::meshes() const {
  std::vector<LayerMesh> out;
  if (is_crate) {
    for (const CrateMesh& m : crate.meshes)
      out.push_back({m.path,
                     !m.unmarkable.empty() ? m.unmarkable
                     : m.has_cage          ? ""
                                           : "no valid cage",
                     m.has_cage ? &m.cage : nullptr, m.composed});
  } else {
    for (const UsdaMesh& m : usda.meshes)
      out.push_back({m.path, m.unmarkable, m.has_cage ? &m.cage : nullptr, m.composed});
  }
  return out;
}

std::vector<std::string> UsdLayer::asset_arcs() const {
  if (!is_crate) return usda.asset_arcs;
  std::vector<std::string> a = crate.sublayers;
  a.insert(a.end(), crate.arc_assets.begin(), crate.arc_assets.end());
  return a;
}

std::string UsdLayer::rewrite(const std::vector<std::size_t>& mesh_index,
                              const std::vector<Positions>& positions) const {
  return is_crate ? rewrite_crate_points(crate, mesh_index, positions)
                  : rewrite_usda_points(usda, mesh_index, positions);
}

std::vector<std::string> UsdLayer::notes(const std::string& prefix) const {
  if (is_crate) return describe_crate(crate, prefix);
  std::vector<std::string> out;
  for (const UsdaMesh& m : usda.meshes)
    if (!m.unmarkable.empty())
      out.push_back(prefix + m.path + " (line " + std::to_string(m.line) + ", " + m.specifier +
                    " Mesh): not marked: " + m.unmarkable);
  return out;
}

bool looks_like_usd_layer(const std::string& prefix) {
  return prefix.rfind("#usda", 0) == 0 || prefix.rfind("PXR-USDC", 0) == 0;
}

UsdLayer parse_usd_layer(const std::string& bytes, const std::string& name, DecodeBudget* budget) {
  UsdLayer l;
  l.is_crate = bytes.rfind("PXR-USDC", 0) == 0;
  if (l.is_crate)
    l.crate = parse_crate(bytes, name, budget);
  else
    l.usda = parse_usda(bytes, name);
  return l;
}

}  // namespace cagemark::usd
