#pragma once
/// \file layer_stack.h
/// USD layers as pipelines ship them: a top layer (`Rook.usd`) whose subLayers, references and
/// payloads name other layers (`Rook_payload.usd` → `Rook_look.usd`, `Rook_geom.usd`), text
/// (USDA) or binary (crate) alike.
///
/// read_usd_layer_asset reads a `.usd`/`.usda`/`.usdc` file. A layer that names no other layer
/// is read alone (UsdaAsset, CrateAsset). A layer that does is the top of a stack: every layer
/// it names is followed, depth first, each once, with the same confinement as glTF URIs: the
/// asset path must be relative (no scheme, no leading '/', '~' or '\', no '..' part) and the
/// file must resolve, links followed, inside the top layer's folder. Names that are not USD
/// layers (`.mtlx`, images) are not followed. A missing layer, or one refused by confinement,
/// is reported by name with the layer that names it, and the rest of the stack is still read.
///
/// Marking: each layer's meshes are judged by that layer's own rules (usda.h, crate.h; a mesh
/// whose layer composes its geometry from elsewhere is not marked there, the layer that holds
/// the geometry is); the stack's meshes are all of them (label "<layer>:<prim path>", where =
/// {"layer", "prim_path"}). Opinions that a stronger layer may author on a marked mesh's
/// points are not resolved. Writing gives one file per layer: the top layer as the output
/// path, every other layer at its path relative to the top layer's folder under the output's
/// folder, marked layers rewritten as their format does it, the others copied unchanged.
#include <memory>
#include <string>
#include <vector>

#include "formats/asset.h"

namespace cagemark {

/// A followed layer of a stack.
struct StackLayer {
  std::string rel;     ///< path relative to the top layer's folder ("Rook_geom.usd")
  std::string format;  ///< "usda" or "usdc"
  std::size_t marked = 0;
};

class UsdStackAsset;

/// read_asset for one USD layer file (format by content): a lone layer or a stack.
std::unique_ptr<Asset> read_usd_layer_asset(const std::string& bytes, const std::string& path);

/// The stack view of an asset read by read_usd_layer_asset (nullptr for a lone layer).
const UsdStackAsset* as_usd_stack(const Asset& a);

/// Layers and problems of a stack, for `inspect`.
struct UsdStackReport {
  std::vector<StackLayer> layers;
  std::vector<std::string> missing;  ///< "<layer names it>: <asset path>: <why>"
  std::vector<std::string> refused;  ///< "<layer>:<prim path>: <reason>" for unmarked meshes
  std::vector<std::string> skipped;  ///< assets that are not USD layers, not followed
};
UsdStackReport usd_stack_report(const UsdStackAsset& s);

}  // namespace cagemark
