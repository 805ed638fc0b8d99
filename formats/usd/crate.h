#pragma once
/// \file crate.h
/// USD binary crate layers (.usdc, and .usd files starting with `PXR-USDC`) as cagemark assets.
/// The reader is cagemark's own (crate_file.h lists the layout and the versions read: 0.7.0 to
/// 0.10.x); no USD library is packaged for Debian.
///
/// Meshes: every prim spec of type `Mesh`, with the UsdGeomMesh attributes that make a cage
/// (points, faceVertexCounts, faceVertexIndices, subdivisionScheme, interpolateBoundary,
/// triangleSubdivisionRule, creases, corners, holes, orientation), mapped to a cage by the same
/// rules as the USDA reader (usda.h), and its xformOps (listed, never applied: a cage lives in
/// its mesh's own space). Which meshes are marked also follows usda.h: a `def` outside class,
/// over and variants, with no composition arc on it or an ancestor.
///
/// Marking in place: the layer is written back byte for byte, except the raw float32/float64
/// values of each marked mesh's `points` arrays, overwritten in place (same length, same
/// layout; values whose float bits do not change keep their bytes). Point arrays are never
/// compressed in a crate layer (USD compresses scalar int and float arrays only); one flagged
/// compressed is refused. Time samples of `points`: the cage is the default value, or the
/// earliest sample when there is no default; every sample is moved by the same displacement as
/// the cage (marked − original), so the animation carries the mark at every frame. A sample
/// with another point count, or another type, makes the mesh unmarkable. Equal arrays are
/// stored once in a crate: a points array that some other value also uses (another mesh's
/// points, a primvar) makes the mesh unmarkable, since writing it would change both.
#include <memory>
#include <string>
#include <vector>

#include "formats/asset.h"
#include "formats/scalar.h"
#include "formats/usd/usda_scan.h"

namespace cagemark {

/// One array of a mesh's points in the layer: where its raw values start and how they are stored.
struct CratePointArray {
  std::uint64_t offset = 0;               ///< first byte of the raw x y z values
  ScalarType type = ScalarType::Float32;  ///< Float32 (point3f[]) or Float64 (point3d[])
  double time = 0;                        ///< sample time (unused for the default value)
  bool is_default = false;                ///< the attribute's default value, not a time sample
  std::vector<double> values;             ///< 3 per point, as stored
};

/// One Mesh prim of a crate layer.
struct CrateMesh {
  std::string path;
  std::string specifier;   ///< "def", "over" or "class"
  std::string unmarkable;  ///< empty when the mesh is marked; else why not
  bool composed = false;   ///< unmarkable through composition (arcs, variants, over, class)
  bool has_cage = false;
  Cage cage;
  bool left_handed = false;
  std::vector<CratePointArray> points;  ///< the cage's array first, then the other samples
  std::vector<std::string> xform_ops;   ///< "xformOp:translate = (0, 1, 0)", in xformOpOrder
  bool animated = false;                ///< points has time samples
  std::string tags;                     ///< scheme, boundary rule and tag counts as authored
  std::size_t points_count = 0,
              faces_count = 0;  ///< as authored (also for meshes that are no cage)
};

/// A parsed crate layer.
struct CrateDocument {
  std::string source;
  std::string name;
  std::string version;  ///< "0.8.0"
  std::vector<CrateMesh> meshes;
  std::vector<std::string> arcs;        ///< "<prim path>: <arc> @asset@<prim>"
  std::vector<std::string> sublayers;   ///< asset paths of the layer's subLayers
  std::vector<std::string> arc_assets;  ///< asset paths of every reference and payload
};

/// How many array values the readers of one asset may decode in all. A crate stores equal
/// arrays once and any number of values may name one: without a budget a small hostile layer
/// (or many of them in a USDZ or a stack) could make the reader decode the same megabytes
/// thousands of times. The budget is --max-buffer-bytes worth of doubles, shared across the
/// layers of one asset.
struct DecodeBudget {
  std::size_t values = 0;
  /// Counts n more decoded values; InputError naming --max-buffer-bytes when over.
  void take(std::size_t n, const std::string& where);
};

/// Parses a crate layer. InputError for a damaged or unsupported layer (every offset, size and
/// count is checked). A mesh whose geometry is no valid cage (non-manifold, a bow-tie, bad
/// indices) is kept with the reason in `unmarkable`: production layers mix both.
CrateDocument parse_crate(const std::string& bytes, const std::string& name,
                          DecodeBudget* budget = nullptr);

/// The layer's bytes with positions[k] written into mesh_index[k]'s point arrays (an empty
/// matrix keeps that mesh). UsageError on a row count mismatch, a non-finite value, or one out
/// of float range for point3f.
std::string rewrite_crate_points(const CrateDocument& doc,
                                 const std::vector<std::size_t>& mesh_index,
                                 const std::vector<Positions>& positions);

/// Lines for Asset::notes: the crate version, each mesh's xformOps and animation, and each
/// unmarked mesh with its authored tags and why it is not marked; each line starts with prefix.
std::vector<std::string> describe_crate(const CrateDocument& doc, const std::string& prefix);

class CrateAsset final : public Asset {
 public:
  /// InputError when no Mesh prim of the layer can be marked (the message lists them and why).
  explicit CrateAsset(CrateDocument doc);
  std::vector<WrittenFile> write(const std::string& output, const std::vector<Positions>& positions,
                                 const AssetWriteOptions& options) const override;
  const CrateDocument& document() const { return doc_; }
  std::vector<std::string> refused;  ///< "<prim path>: <reason>" for each unmarked Mesh prim

 private:
  CrateDocument doc_;
  std::vector<std::size_t> marked_;
};

std::unique_ptr<Asset> read_crate_asset(const std::string& bytes, const std::string& path);

}  // namespace cagemark
