#pragma once
/// \file usda.h
/// USD ASCII (.usda) layers as cagemark assets: one cage per plain `def Mesh` prim, written back
/// with only the `points` numbers of marked meshes changed (every other byte is kept), and a
/// fresh minimal layer for format changes. No USD library is packaged for Debian, so this reads
/// the subset that pipelines write for cages (usda_scan.h lists the grammar).
///
/// USD → cage (UsdGeomMesh schema, PxOsd's mapping to OpenSubdiv):
/// - `points` (point3f[]) are the cage positions. Values are parsed as double and rounded to
///   float, as USD stores them (point3d[]/double3[] stay double). `faceVertexCounts` /
///   `faceVertexIndices` give the faces; counts must sum to the index count and indices must lie
///   in [0, #points).
/// - `subdivisionScheme`: catmullClark (the fallback when unauthored), loop, bilinear, and `none`
///   (a polygonal mesh). `none` is read as Bilinear: bilinear refinement reproduces the polygons
///   themselves, which is what a renderer shows for `none`. scheme_given is always true: USD's
///   fallback is a statement, not silence.
/// - `interpolateBoundary` none / edgeOnly / edgeAndCorner (fallback edgeAndCorner, not
///   SubdivTags' default); `triangleSubdivisionRule` smooth → smooth_triangles.
/// - Creases: `creaseLengths` splits `creaseIndices` into chains (each >= 2 points); a chain of n
///   points gives n-1 Crease edges. `creaseSharpnesses` holds one value per chain or one per edge,
///   told apart by its length (when every chain is one edge both readings agree). Corners from
///   `cornerIndices`/`cornerSharpnesses` (equal lengths), holes from `holeIndices`. Negative
///   sharpness is clamped to 0 as OpenSubdiv does. Other lengths are refused (InputError).
/// - `orientation = "leftHanded"`: each face is reversed keeping its first index (PxOsd's rule),
///   so every cage is counter-clockwise seen from outside; the file's indices are never rewritten.
/// - Time samples: the default value is used when one is authored (samples are left as they are,
///   so a renderer at a sampled time shows the unmarked points); a recognised attribute given
///   only as time samples makes the mesh unmarkable.
///
/// Which meshes are marked: a Mesh prim is a cage when it is a `def`, not inside a `class` or
/// `over`, not inside a variant, and neither it nor an ancestor has references, payloads,
/// inherits, specializes or variant sets (any of those may supply or override its geometry), and
/// it authors default points and faces. A layer with some plain meshes gets those marked; the
/// others are listed in UsdaAsset::refused with the reason. A layer with none is an InputError
/// naming each Mesh prim and why, and how to flatten it (`usdcat --flatten`). Binary USD (usdc)
/// is refused by formats/asset.cpp before it gets here.
#include <memory>
#include <string>
#include <vector>

#include "formats/asset.h"
#include "formats/scalar.h"

namespace cagemark {

/// One Mesh prim of a layer.
struct UsdaMesh {
  std::string path;          ///< prim path, e.g. "/World/Cube" ("/A{set=v}B" inside variants)
  std::size_t line = 0;      ///< 1-based line of the prim's `def`/`over`/`class`
  std::string specifier;     ///< "def", "over" or "class"
  std::string unmarkable;    ///< empty when the mesh is a cage to mark; else why not
  bool composed = false;     ///< unmarkable through composition (arcs, variants, over, class)
  bool has_cage = false;     ///< the prim authors complete geometry and `cage` holds it
  Cage cage;                 ///< validated cage (name = the prim's name) when has_cage
  bool left_handed = false;  ///< orientation = "leftHanded" (faces were reversed on reading)
  std::vector<CoordinateSlot> slots;  ///< 3 per vertex: the `points` numbers in the source
};

/// A parsed layer: its bytes and every Mesh prim, in file order.
struct UsdaDocument {
  std::string source;
  std::string name;  ///< for messages (file stem)
  std::vector<UsdaMesh> meshes;
  std::vector<std::string> arcs;  ///< "<prim path>: <arc> <target>" for each composition arc
  std::vector<std::string> sublayers;
  std::vector<std::string>
      asset_arcs;  ///< asset paths of subLayers, references, payloads (usda_scan.h)
};

/// Parses a layer. InputError (with the line) on malformed USDA, on malformed or inconsistent
/// Mesh attributes of a plain mesh, and on plain meshes that fail cage validation. Meshes that
/// are not plain are parsed too; their geometry problems only go into `unmarkable`.
UsdaDocument parse_usda(const std::string& bytes, const std::string& name);

/// An asset over a parsed layer: meshes = the markable Mesh prims (label = prim path,
/// where = {"prim_path": path}).
class UsdaAsset final : public Asset {
 public:
  /// InputError when no Mesh prim of the layer can be marked (the message lists them and why).
  explicit UsdaAsset(UsdaDocument doc);

  /// The layer with positions[i] (#V_i × 3) in place of meshes[i]'s points: only the numbers
  /// whose stored value changes are rewritten (shortest round-trip text of the value at the
  /// declared precision, so float points are quantised to float as USD would), every other byte
  /// is kept, `extent` included (a bounding-box hint; the mark moves points by about the
  /// strength α of the largest side, so the authored extent may be off by that much). An empty
  /// matrix keeps mesh i. UsageError on a row count mismatch or a non-finite value, or one
  /// beyond the float range for point3f. Options are unused (no compression in USDA).
  std::vector<WrittenFile> write(const std::string& output, const std::vector<Positions>& positions,
                                 const AssetWriteOptions& options) const override;

  const UsdaDocument& document() const { return doc_; }
  /// "<prim path>: <reason>" for each Mesh prim that is not marked.
  std::vector<std::string> refused;

 private:
  UsdaDocument doc_;
  std::vector<std::size_t> marked_;  ///< doc_.meshes index of each of meshes[]
};

/// read_asset for a .usda: parse_usda + UsdaAsset.
std::unique_ptr<Asset> read_usda_asset(const std::string& bytes, const std::string& path);

/// The layer's bytes with the given meshes' points replaced (doc.meshes index → #V × 3; an
/// empty matrix keeps that mesh). What UsdaAsset::write does.
std::string rewrite_usda_points(const UsdaDocument& doc, const std::vector<std::size_t>& mesh_index,
                                const std::vector<Positions>& positions);

/// A fresh minimal layer (`#usda 1.0`, defaultPrim "Cages", upAxis "Y", metersPerUnit 1: the
/// glTF/OBJ conventions) with a `def Xform "Cages"` holding one `def Mesh` per cage (prim name
/// from cage.name made a unique identifier), with every tag: subdivisionScheme (a cage without
/// a scheme gets the embed default: loop when all faces are triangles, else catmullClark),
/// interpolateBoundary, triangleSubdivisionRule, orientation "rightHanded", creases as 2-point
/// chains with one sharpness each, corners, holes, and extent. Points are point3f, written as
/// the shortest text of each value rounded to float. Validates every cage (InputError).
std::string serialize_usda(const std::vector<Cage>& cages);

}  // namespace cagemark
