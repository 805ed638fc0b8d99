#pragma once
/// \file usd_layer.h
/// One USD layer, text or crate, behind one interface: its Mesh prims (markable or why not),
/// the asset paths it names, and its bytes with marked points. Internal to formats/usd/ (used
/// by layer stacks and USDZ packages).
#include <string>
#include <vector>

#include "formats/usd/crate.h"
#include "formats/usd/usda.h"

namespace cagemark::usd {

struct LayerMesh {
  std::string path;
  std::string unmarkable;  ///< "" when the mesh is marked
  const Cage* cage = nullptr;
  bool composed = false;  ///< unmarkable through composition (arcs, variants, over, class)
};

struct UsdLayer {
  bool is_crate = false;
  UsdaDocument usda;
  CrateDocument crate;

  std::vector<LayerMesh> meshes() const;
  /// subLayers, references and payloads, in file order.
  std::vector<std::string> asset_arcs() const;
  const std::string& source() const { return is_crate ? crate.source : usda.source; }
  /// Asset::notes lines for this layer (crate: describe_crate; USDA: the unmarked meshes).
  std::vector<std::string> notes(const std::string& prefix) const;
  /// The layer with positions[k] for doc mesh mesh_index[k] (usda or crate rewrite).
  std::string rewrite(const std::vector<std::size_t>& mesh_index,
                      const std::vector<Positions>& positions) const;
};

/// True when `prefix` starts like a USD layer (`#usda` or `PXR-USDC`).
bool looks_like_usd_layer(const std::string& prefix);

/// Parses a layer by its first bytes (crate magic, else USDA). InputError as the readers do.
UsdLayer parse_usd_layer(const std::string& bytes, const std::string& name,
                         DecodeBudget* budget = nullptr);

}  // namespace cagemark::usd
