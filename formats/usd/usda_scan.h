#pragma once
/// \file usda_scan.h
/// The layer walk of the USDA reader: prims, their composition arcs, and the raw values of the
/// UsdGeomMesh attributes a cage needs, with the byte range of every `points` coordinate.
/// Internal to formats/usd/ (usda.h is the public face).
///
/// Grammar covered (sdf/textFileFormat.yy, the subset pipelines write): layer metadata `( … )`;
/// `def` / `over` / `class` prims with an optional type name, prim metadata and nested prims;
/// `variantSet "name" = { "variant" ( … ) { … } … }`; `reorder nameChildren|properties = […]`;
/// attributes `[custom] [uniform|config|varying] type[[]] name[.timeSamples|.connect|.spline]
/// [= value] [( metadata )]` and relationships `[custom] [varying] rel name [= targets]`, either
/// optionally prefixed by a list op (add, append, prepend, delete, reorder). Everything that is
/// not a Mesh attribute listed below is skipped as a balanced value. Nesting is bounded
/// (kMaxPrimDepth prims, kMaxBracketDepth brackets) so hostile input cannot exhaust the stack.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "formats/scalar.h"

namespace cagemark::usd {

constexpr std::size_t kMaxPrimDepth = 128;
constexpr std::size_t kMaxBracketDepth = 256;
constexpr std::size_t kMaxAssetArcs = 4096;

/// One authored attribute value (default value only; time samples are flagged, not kept).
struct RawInts {
  bool present = false;       ///< a default value other than None was authored
  bool time_samples = false;  ///< `name.timeSamples = {…}` was authored
  std::size_t line = 0;
  std::vector<std::int64_t> values;
};
struct RawFloats {
  bool present = false;
  bool time_samples = false;
  std::size_t line = 0;
  std::vector<double> values;  ///< already rounded to float (the declared type is float[])
};
struct RawToken {
  bool present = false;
  bool time_samples = false;
  std::size_t line = 0;
  std::string value;
};
struct RawPoints {
  bool present = false;
  bool time_samples = false;
  std::size_t line = 0;
  ScalarType type =
      ScalarType::Float32;     ///< Float32 for point3f[]/float3[], Float64 for point3d[]/double3[]
  std::vector<double> values;  ///< 3 per point, rounded to the declared precision
  std::vector<CoordinateSlot> slots;  ///< 3 per point: where each number is in the source
};

enum class Specifier { Def, Over, Class };

/// "def", "over" or "class".
const char* specifier_name(Specifier s);

/// A prim of type Mesh with the attributes a cage needs.
struct RawMesh {
  std::string path;      ///< e.g. "/World/Geo/Cube"; variant selections as "/A{set=v}B"
  std::size_t line = 0;  ///< line of the prim's specifier
  Specifier specifier = Specifier::Def;
  std::vector<std::string> hidden;  ///< why the geometry is not this layer's alone (empty = plain)
  RawPoints points;
  RawInts face_vertex_counts, face_vertex_indices;
  RawInts crease_indices, crease_lengths, corner_indices, hole_indices;
  RawFloats crease_sharpnesses, corner_sharpnesses;
  RawToken subdivision_scheme, interpolate_boundary, triangle_subdivision_rule, orientation;
};

/// What a layer walk found.
struct LayerScan {
  std::vector<RawMesh> meshes;         ///< every Mesh prim (any specifier), in file order
  std::vector<std::string> arcs;       ///< "<path>: <arc> <target>" for every prim with an arc
  std::vector<std::string> sublayers;  ///< asset paths of the layer's subLayers
  /// Asset paths (without the @ quotes) of every subLayer, reference and payload, in file order,
  /// deleted list items excepted: the layers a layer stack follows (at most kMaxAssetArcs).
  std::vector<std::string> asset_arcs;
  std::size_t prims = 0;  ///< all prims seen
};

/// Walks a whole layer. `label` prefixes messages. InputError (with the line) on anything that is
/// not USDA, on malformed values of the recognised Mesh attributes, on an attribute authored twice
/// in one prim, and on nesting beyond the limits.
LayerScan scan_layer(const std::string& source, const std::string& label);

}  // namespace cagemark::usd
