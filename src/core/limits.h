#pragma once
/// \file limits.h
/// Upper bounds on what one input may make cagemark read, allocate or loop over. Every reader
/// treats its input as hostile: it checks declared sizes against these limits (and against the
/// bytes that can back them) before it allocates, so an oversized or lying file is an
/// InputError that names the limit and the command-line flag that raises it, never a
/// std::bad_alloc or an out-of-memory kill.
///
/// The defaults are safe for a CI stage (a few GiB of memory): well above every real cage the
/// pipeline can mark (the spectral analysis of a 2M-vertex cage already takes hours), well
/// below what would exhaust a runner. The CLI sets them from its global flags
/// (tools/cli.cpp: `--max-file-bytes`, `--max-vertices`, ...) before any work; library users
/// call set_limits() or hold a ScopedLimits. Header-only on purpose: core has no state beyond it.
///
/// Threading: limits() may be read from any thread; set_limits()/ScopedLimits must run before
/// worker threads start (the CLI sets them once, before dispatching a command).
#include <cstddef>
#include <string>

#include "core/error.h"

namespace cagemark {

/// The limits, one field per flag (the flag is the field's name with `--max-` and dashes).
struct Limits {
  /// Any single input file (asset, sibling .bin, record), in bytes. --max-file-bytes
  std::size_t max_file_bytes = std::size_t(256) << 20;
  /// Vertices (points) of one cage or one decoded mesh/primitive. --max-vertices
  std::size_t max_vertices = 2'000'000;
  /// Faces (polygons or triangles) of one cage or decoded mesh. --max-faces
  std::size_t max_faces = 4'000'000;
  /// Face-vertex indices (sum of face sizes) of one cage or decoded mesh. --max-face-indices
  std::size_t max_face_indices = 16'000'000;
  /// Bytes of one decoded buffer (glTF buffer from a data: URI, external .bin or GLB chunk;
  /// decoded Draco data), and of an accessor's elements. --max-buffer-bytes
  std::size_t max_buffer_bytes = std::size_t(256) << 20;
  /// Nesting depth of a JSON document (glTF JSON, records). --max-json-depth
  std::size_t max_json_depth = 64;
  /// Meshes (cages) in one asset: glTF meshes, USD Mesh prims. --max-meshes
  std::size_t max_meshes = 4096;
  /// One reference record (file, or text in a registry), in bytes. Checked before the record is
  /// read or parsed; a record takes about 180 bytes per cage vertex, so the default serves
  /// cages of ~90k vertices (the largest test cage has 7k), and a hostile record under it is
  /// refused in well under a second. --max-record-bytes
  std::size_t max_record_bytes = std::size_t(16) << 20;
  /// Values (numbers, strings, arrays, objects...) in one glTF JSON document, counted before a
  /// document is built from it: each costs up to a few hundred bytes once parsed (tinygltf
  /// converts `extras` into its own tree), and real glTF JSON holds few (the data are in
  /// buffers). --max-json-values
  std::size_t max_json_values = 2'000'000;
};

namespace detail {
inline Limits& limits_storage() {
  static Limits current;
  return current;
}
}  // namespace detail

/// The limits in force (the defaults until set_limits).
inline const Limits& limits() { return detail::limits_storage(); }

/// Replaces the limits in force; UsageError when a field is 0 (a limit of 0 refuses everything;
/// the message names the flag).
inline void set_limits(const Limits& l) {
  const struct {
    std::size_t value;
    const char* flag;
  } fields[] = {{l.max_file_bytes, "--max-file-bytes"},
                {l.max_vertices, "--max-vertices"},
                {l.max_faces, "--max-faces"},
                {l.max_face_indices, "--max-face-indices"},
                {l.max_buffer_bytes, "--max-buffer-bytes"},
                {l.max_json_depth, "--max-json-depth"},
                {l.max_meshes, "--max-meshes"},
                {l.max_record_bytes, "--max-record-bytes"},
                {l.max_json_values, "--max-json-values"}};
  for (const auto& f : fields)
    if (f.value == 0)
      throw UsageError(std::string(f.flag) +
                       " must be at least 1 (a limit of 0 refuses every input)");
  detail::limits_storage() = l;
}

/// Sets limits for a scope and restores the previous ones when it ends (CLI runs, tests).
class ScopedLimits {
 public:
  explicit ScopedLimits(const Limits& l) : saved_(limits()) { set_limits(l); }
  ~ScopedLimits() { detail::limits_storage() = saved_; }
  ScopedLimits(const ScopedLimits&) = delete;
  ScopedLimits& operator=(const ScopedLimits&) = delete;

 private:
  Limits saved_;
};

/// Throws InputError "<where>: <value> <what> exceed the limit of <max>; raise it with <flag>"
/// when value > max. `where` names the file or element ("a (OBJ)", "mesh 0 of 'x.glb'"); a
/// reader that counts as it goes passes max + 1 as soon as the count goes over.
inline void check_limit(const std::string& where, std::size_t value, std::size_t max,
                        const char* what, const char* flag) {
  if (value <= max) return;
  throw InputError(where + ": " + std::to_string(value) + " " + what + " exceed the limit of " +
                   std::to_string(max) + "; raise it with " + flag);
}

/// The mesh-size checks every reader makes as soon as it knows (or has counted) the sizes.
inline void check_vertex_limit(const std::string& where, std::size_t vertices) {
  check_limit(where, vertices, limits().max_vertices, "vertices", "--max-vertices");
}
inline void check_face_limit(const std::string& where, std::size_t faces) {
  check_limit(where, faces, limits().max_faces, "faces", "--max-faces");
}
inline void check_face_index_limit(const std::string& where, std::size_t indices) {
  check_limit(where, indices, limits().max_face_indices, "face-vertex indices",
              "--max-face-indices");
}
inline void check_buffer_limit(const std::string& where, std::size_t bytes) {
  check_limit(where, bytes, limits().max_buffer_bytes, "buffer bytes", "--max-buffer-bytes");
}
inline void check_mesh_limit(const std::string& where, std::size_t meshes) {
  check_limit(where, meshes, limits().max_meshes, "meshes", "--max-meshes");
}
inline void check_json_depth_limit(const std::string& where, std::size_t depth) {
  check_limit(where, depth, limits().max_json_depth, "levels of JSON nesting", "--max-json-depth");
}
inline void check_json_values_limit(const std::string& where, std::size_t values) {
  check_limit(where, values, limits().max_json_values, "JSON values", "--max-json-values");
}

}  // namespace cagemark
