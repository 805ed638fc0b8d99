#pragma once
/// \file cage_io.h
/// Reading and writing control cages as OBJ (with OpenSubdiv's `t` tag lines), OFF and PLY, with
/// a lossless write-back: a document read from a file can be written again with only the vertex
/// coordinates changed, every other byte (faces and their order, tags, comments, normals, UVs,
/// colours, unknown PLY elements, line endings) kept as it was.
///
/// Why our own parsers: OpenMesh's readers drop OpenSubdiv tags, comments and unknown elements,
/// and may reorder or split non-manifold input, so they cannot give a lossless write-back where
/// only the positions change. Readers here treat input as hostile: they never allocate from a
/// declared count that the file's size cannot back, and every failure is an InputError that says
/// where (line number or element index) and what is needed. After parsing, every cage goes
/// through validate_polygon_cage (mesh/mesh.h): degenerate faces, bad indices or tags and
/// non-finite coordinates are refused, and so are vertices that no face uses (a cage cannot have
/// them). Non-manifold meshes are read as they are: embed marks them on their manifold split.
///
/// Format notes (what is accepted):
/// - OBJ: `v x y z [w | r g b | w r g b]` (w is ignored, as for polygons), `f` with `a`, `a/b`,
///   `a//c`, `a/b/c` and negative (relative) indices; `vt`, `vn`, `g`, `o`, `s`, `usemtl`,
///   `mtllib`, `l`, `p` and other keyword lines are kept and ignored. Tags (0-based indices):
///   `t crease 2k/1/0 ...` = k separate edges (v0 v1)(v2 v3)... as OpenSubdiv's regression reader
///   pairs them, with 1 shared sharpness or k (one per edge); `t crease n/(n-1)/0 ...` (n >= 3) is
///   a chain v0-v1-...-v(n-1) with one sharpness per edge (the RenderMan form);
///   `t corner n/1/0` or `n/n/0`; `t interpolateboundary 1/0/0 k` (0 none, 1 edge-and-corner,
///   2 edge-only); `t hole n/0/0 faces...`; `t smoothtriangles 0/0/1 catmark|smooth` (OpenSubdiv:
///   "smooth" sets TRI_SUB_SMOOTH, "catmark" keeps the default); `facevaryinginterpolateboundary`
///   and unknown tags are kept on rewrite and ignored. Negative sharpness is clamped to 0 as
///   OpenSubdiv does. Scheme: the comment `# cagemark scheme: <name>` if present, else the file
///   name prefix (`catmark_`, `loop_`, `bilinear_`); neither leaves SubdivTags defaults with
///   scheme_given = false. Line continuations (`\` at end of line) are refused.
/// - OFF: header `OFF` with optional `ST`, `C`, `N` prefixes (`COFF`, `NOFF`, `CNOFF`, `STOFF`);
///   counts on the header line or the next one; one vertex per line (x y z first, extra values
///   such as colours or normals kept verbatim), one face per line (`n i0 ... i(n-1)`, then an
///   optional colour that is kept); `#` comments; the edge count is ignored. `4OFF`, `nOFF` and
///   `OFF BINARY` are refused.
/// - PLY: ascii, binary_little_endian, binary_big_endian; LF, CRLF or CR header line endings;
///   `vertex` element with x, y, z of any scalar type; `face` element with a `vertex_indices` or
///   `vertex_index` list of any integer count/index types; other properties and elements are
///   skipped on read and kept on rewrite.
/// OFF and PLY carry no subdivision tags: scheme_given = false and tags stay at their defaults.
#include <optional>
#include <string>
#include <vector>

#include "formats/scalar.h"
#include "mesh/cage.h"

namespace cagemark {

enum class CageFormat { Obj, Off, Ply };

/// "OBJ", "OFF" or "PLY".
const char* format_name(CageFormat f);
/// The extensions read_cage understands, for messages: ".obj, .off, .ply".
const char* supported_extensions();
/// True when the format can carry SubdivTags (creases, corners, holes, boundary rule, scheme);
/// only OBJ can. A converter should warn before writing a tagged cage to OFF or PLY.
bool format_keeps_tags(CageFormat f);

/// Picks the format from the path's extension (case-insensitive), corrected by the magic bytes
/// at the start of bytes_prefix (a few KiB are enough): "ply" + EOL is PLY, a first token like
/// `OFF`/`COFF` is OFF, a file starting with OBJ statements is OBJ. Recognised formats this build
/// cannot read (glTF, GLB, Draco, USDA) are an InputError; an unknown extension with unknown
/// content is a UsageError listing the supported extensions.
CageFormat format_from_path(const std::string& path, const std::string& bytes_prefix);

/// A cage as read, plus everything needed to write the file back with only positions changed.
struct CageDocument {
  Cage cage;
  CageFormat format = CageFormat::Obj;
  std::string source;  ///< the bytes as read
  /// OBJ: the subdivision scheme came from the file name's prefix (`loop_...`), not from a
  /// `# cagemark scheme:` comment; a copy written under another name must say it (asset.cpp).
  bool scheme_from_name = false;

  /// Where each coordinate lives in `source`: 3 slots per vertex (x, y, z), in vertex order and
  /// increasing offsets. For diagnostics and tests; rewrite_positions uses them.
  const std::vector<CoordinateSlot>& coordinate_slots() const { return slots_; }

 private:
  std::vector<CoordinateSlot> slots_;
  friend CageDocument parse_cage(const std::string& bytes, CageFormat format,
                                 const std::string& name);
};

/// Parses bytes as the given format; `name` becomes cage.name (and selects the OBJ scheme by
/// its prefix). InputError, naming the file and the line, on any malformed or invalid input.
CageDocument parse_cage(const std::string& bytes, CageFormat format, const std::string& name);

/// The subdivision scheme OpenSubdiv's file naming gives an OBJ named `name` (its stem):
/// `catmark_` Catmull-Clark, `loop_` Loop, `bilinear_` bilinear; none otherwise.
std::optional<Scheme> obj_scheme_from_name(const std::string& name);

/// Reads a file (core/file_io.h read_file, so its size limit applies), detects its format with
/// format_from_path and parses it; the cage name is the file stem.
CageDocument read_cage(const std::string& path);

/// The document's bytes with the vertex coordinates replaced by new_positions (#V by 3, same
/// vertex order). Coordinates whose value is unchanged (same double bits) keep their original
/// text; changed ones are written as the shortest round-trip decimal (std::to_chars), or, in
/// binary PLY, in place with the property's own type (integer types rounded to nearest).
/// UsageError when the row count differs from the vertex count, a value is not finite, or a
/// value does not fit an integer/float property.
std::string rewrite_positions(const CageDocument& doc, const Positions& new_positions);

/// Options of a fresh serialisation.
struct SerializeOptions {
  bool ply_binary = true;  ///< PLY: binary_little_endian with double coordinates, else ascii
};

/// Fresh serialisation of any cage (e.g. for convert). OBJ writes `# cagemark scheme: <name>`
/// when scheme_given, then v / f lines and the tags as OpenSubdiv tag lines; OFF and PLY write
/// geometry only (see format_keeps_tags). Coordinates are shortest round-trip decimals (or
/// doubles in binary PLY), so parse_cage(serialize_cage(c)) gives back c's positions exactly.
std::string serialize_cage(const Cage& cage, CageFormat format,
                           const SerializeOptions& options = {});

}  // namespace cagemark
