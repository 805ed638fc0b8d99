// UsdGeomMesh attributes → Cage. Rules follow the UsdGeomMesh schema (fallbacks, ValidateTopology)
// and PxOsd's refinerFactory (crease chains, per-chain vs per-edge sharpness, leftHanded winding);
// where PxOsd only warns and ignores (bad crease lengths, missing edges), we refuse: a watermark
// made on tags the renderer silently drops would be fitted to the wrong surface.
#include "formats/usd/usda_mesh.h"

#include <algorithm>
#include <cstdint>

#include "core/error.h"
#include "core/limits.h"
#include "formats/text/text_scan.h"
#include "mesh/mesh.h"

namespace cagemark::usd {

namespace {

struct Fail {
  const RawMesh& m;
  const std::string& label;
  [[noreturn]] void operator()(std::size_t line, const std::string& what) const {
    // Crate layers have no lines: their messages name the prim only.
    if (!line && !m.line) detail::fail(label, "Mesh " + m.path + ": " + what);
    detail::fail_at_line(label, line ? line : m.line, "Mesh " + m.path + ": " + what);
  }
};

std::string prim_name(const std::string& path) {
  const std::size_t cut = path.find_last_of("/}");
  return cut == std::string::npos ? path : path.substr(cut + 1);
}

/// Indices in [0, bound), as uint32.
std::vector<std::uint32_t> checked_indices(const RawInts& r, std::size_t bound, const char* what,
                                           const char* bound_name, const Fail& fail) {
  std::vector<std::uint32_t> out;
  out.reserve(r.values.size());
  for (std::size_t k = 0; k < r.values.size(); ++k) {
    const std::int64_t v = r.values[k];
    if (v < 0 || static_cast<std::uint64_t>(v) >= bound)
      fail(r.line, std::string(what) + "[" + std::to_string(k) + "] = " + std::to_string(v) +
                       " is outside [0, " + std::to_string(bound) + "), the range of " +
                       bound_name);
    out.push_back(static_cast<std::uint32_t>(v));
  }
  return out;
}

void read_topology(const RawMesh& m, Cage& c, bool left_handed, const Fail& fail) {
  const std::size_t nv = m.points.values.size() / 3;
  if (nv > UINT32_MAX) fail(m.points.line, "more than 2^32 points");
  const RawInts& counts = m.face_vertex_counts;
  const std::size_t size = m.face_vertex_indices.values.size();
  // Hostile input (core/limits.h): sizes first, before any per-face work or allocation.
  const auto over_limit = [&](std::size_t line, std::size_t n, std::size_t max, const char* what,
                              const char* flag) {
    if (n > max)
      fail(line, std::to_string(n) + " " + what + " exceed the limit of " + std::to_string(max) +
                     "; raise it with " + flag);
  };
  over_limit(m.points.line, nv, limits().max_vertices, "points", "--max-vertices");
  over_limit(counts.line, counts.values.size(), limits().max_faces, "faces", "--max-faces");
  over_limit(m.face_vertex_indices.line, size, limits().max_face_indices, "face-vertex indices",
             "--max-face-indices");
  std::uint64_t total = 0;
  bool over = false;  // stop summing once past the index count: no overflow, a true message
  for (std::size_t f = 0; f < counts.values.size() && !over; ++f) {
    const std::int64_t n = counts.values[f];
    if (n < 3)
      fail(counts.line, "faceVertexCounts[" + std::to_string(f) + "] = " + std::to_string(n) +
                            "; every face needs at least 3 vertices");
    total += static_cast<std::uint64_t>(n);
    over = total > size;
  }
  if (over || total != size)
    fail(m.face_vertex_indices.line,
         "faceVertexCounts add up to " +
             (over ? "more than " + std::to_string(size) : std::to_string(total)) +
             " but faceVertexIndices has " + std::to_string(size) + " entries; they must be equal");
  c.topology.num_vertices = nv;
  c.topology.face_vertices =
      checked_indices(m.face_vertex_indices, nv, "faceVertexIndices", "points", fail);
  c.topology.face_sizes.reserve(counts.values.size());
  for (std::int64_t n : counts.values)
    c.topology.face_sizes.push_back(static_cast<std::uint32_t>(n));
  if (left_handed) {
    // PxOsd: a left-handed face keeps its first index and reverses the others.
    std::size_t o = 0;
    for (std::uint32_t n : c.topology.face_sizes) {
      std::reverse(c.topology.face_vertices.begin() + static_cast<long>(o + 1),
                   c.topology.face_vertices.begin() + static_cast<long>(o + n));
      o += n;
    }
  }
}

void read_creases(const RawMesh& m, Cage& c, const Fail& fail) {
  const auto& idx = m.crease_indices;
  const auto& len = m.crease_lengths;
  const auto& sharp = m.crease_sharpnesses;
  if (!idx.present && !len.present && !sharp.present) return;
  std::uint64_t points = 0, edges = 0;
  bool over = false;  // as for faces: stop once past the index count
  for (std::size_t k = 0; k < len.values.size() && !over; ++k) {
    if (len.values[k] < 2)
      fail(len.line, "creaseLengths[" + std::to_string(k) + "] = " + std::to_string(len.values[k]) +
                         "; a crease chain needs at least 2 points");
    points += static_cast<std::uint64_t>(len.values[k]);
    edges += static_cast<std::uint64_t>(len.values[k] - 1);
    over = points > idx.values.size();
  }
  if (over || points != idx.values.size())
    fail(len.present ? len.line : idx.line,
         "creaseLengths add up to " +
             (over ? "more than " + std::to_string(idx.values.size()) : std::to_string(points)) +
             " but creaseIndices has " + std::to_string(idx.values.size()) +
             " entries; they must be equal");
  const bool per_chain = sharp.values.size() == len.values.size();
  if (!per_chain && sharp.values.size() != edges)
    fail(sharp.present ? sharp.line : len.line,
         "creaseSharpnesses has " + std::to_string(sharp.values.size()) +
             " values; it needs one per "
             "crease (" +
             std::to_string(len.values.size()) + ") or one per crease edge (" +
             std::to_string(edges) + ")");
  const auto v = checked_indices(idx, c.num_vertices(), "creaseIndices", "points", fail);
  std::size_t at = 0, edge = 0;
  for (std::size_t k = 0; k < len.values.size(); ++k) {
    const auto n = static_cast<std::size_t>(len.values[k]);
    for (std::size_t i = 0; i + 1 < n; ++i, ++edge) {
      const double s = per_chain ? sharp.values[k] : sharp.values[edge];
      c.tags.creases.push_back(
          {v[at + i], v[at + i + 1], std::max(0.0, s)});  // OpenSubdiv clamps < 0
    }
    at += n;
  }
}

void read_corners_and_holes(const RawMesh& m, Cage& c, const Fail& fail) {
  const auto& ci = m.corner_indices;
  const auto& cs = m.corner_sharpnesses;
  if (ci.values.size() != cs.values.size())
    fail(cs.present ? cs.line : ci.line, "cornerIndices has " + std::to_string(ci.values.size()) +
                                             " entries but cornerSharpnesses has " +
                                             std::to_string(cs.values.size()) +
                                             "; they must be equal");
  const auto v = checked_indices(ci, c.num_vertices(), "cornerIndices", "points", fail);
  for (std::size_t k = 0; k < v.size(); ++k)
    c.tags.corners.push_back({v[k], std::max(0.0, cs.values[k])});
  c.tags.holes =
      checked_indices(m.hole_indices, c.topology.num_faces(), "holeIndices", "faces", fail);
}

void read_tokens(const RawMesh& m, Cage& c, bool& left_handed, const Fail& fail) {
  const auto bad = [&](const RawToken& t, const char* attr, const char* allowed) {
    fail(t.line, std::string(attr) + " = " + detail::quote(t.value) + " is not one of " + allowed);
  };
  SubdivTags& tags = c.tags;
  tags.scheme_given = true;
  const RawToken& s = m.subdivision_scheme;
  if (!s.present || s.value == "catmullClark")
    tags.scheme = Scheme::CatmullClark;
  else if (s.value == "loop")
    tags.scheme = Scheme::Loop;
  else if (s.value == "bilinear" || s.value == "none")
    tags.scheme = Scheme::Bilinear;
  else
    bad(s, "subdivisionScheme", "catmullClark, loop, bilinear, none");
  const RawToken& b = m.interpolate_boundary;
  if (!b.present || b.value == "edgeAndCorner")
    tags.boundary = BoundaryInterpolation::EdgeAndCorner;
  else if (b.value == "edgeOnly")
    tags.boundary = BoundaryInterpolation::EdgeOnly;
  else if (b.value == "none")
    tags.boundary = BoundaryInterpolation::None;
  else
    bad(b, "interpolateBoundary", "none, edgeOnly, edgeAndCorner");
  const RawToken& t = m.triangle_subdivision_rule;
  if (!t.present || t.value == "catmullClark")
    tags.smooth_triangles = false;
  else if (t.value == "smooth")
    tags.smooth_triangles = true;
  else
    bad(t, "triangleSubdivisionRule", "catmullClark, smooth");
  const RawToken& o = m.orientation;
  if (!o.present || o.value == "rightHanded")
    left_handed = false;
  else if (o.value == "leftHanded")
    left_handed = true;
  else
    bad(o, "orientation", "rightHanded, leftHanded");
}

}  // namespace

std::string missing_geometry(const RawMesh& m) {
  const auto sampled = [](const std::string& attr, std::size_t line) {
    return "'" + attr + "' has only time samples (line " + std::to_string(line) +
           "); cagemark reads a mesh's default values, so author one (e.g. bake the frame to mark)";
  };
  struct Item {
    const char* name;
    bool present, samples;
    std::size_t line;
  };
  const Item items[] = {
      {"points", m.points.present, m.points.time_samples, m.points.line},
      {"faceVertexCounts", m.face_vertex_counts.present, m.face_vertex_counts.time_samples,
       m.face_vertex_counts.line},
      {"faceVertexIndices", m.face_vertex_indices.present, m.face_vertex_indices.time_samples,
       m.face_vertex_indices.line},
      {"creaseIndices", m.crease_indices.present, m.crease_indices.time_samples,
       m.crease_indices.line},
      {"creaseLengths", m.crease_lengths.present, m.crease_lengths.time_samples,
       m.crease_lengths.line},
      {"creaseSharpnesses", m.crease_sharpnesses.present, m.crease_sharpnesses.time_samples,
       m.crease_sharpnesses.line},
      {"cornerIndices", m.corner_indices.present, m.corner_indices.time_samples,
       m.corner_indices.line},
      {"cornerSharpnesses", m.corner_sharpnesses.present, m.corner_sharpnesses.time_samples,
       m.corner_sharpnesses.line},
      {"holeIndices", m.hole_indices.present, m.hole_indices.time_samples, m.hole_indices.line},
      {"subdivisionScheme", m.subdivision_scheme.present, m.subdivision_scheme.time_samples,
       m.subdivision_scheme.line},
      {"interpolateBoundary", m.interpolate_boundary.present, m.interpolate_boundary.time_samples,
       m.interpolate_boundary.line},
      {"triangleSubdivisionRule", m.triangle_subdivision_rule.present,
       m.triangle_subdivision_rule.time_samples, m.triangle_subdivision_rule.line},
      {"orientation", m.orientation.present, m.orientation.time_samples, m.orientation.line}};
  for (const Item& it : items)
    if (!it.present && it.samples) return sampled(it.name, it.line);
  std::string missing;
  for (int k = 0; k < 3; ++k)
    if (!items[k].present) missing += std::string(missing.empty() ? "" : ", ") + items[k].name;
  if (!missing.empty()) return "mesh authors no " + missing + " (nothing to mark)";
  if (m.points.values.empty() || m.face_vertex_counts.values.empty())
    return "mesh has no points or no faces (nothing to mark)";
  return {};
}

Cage build_cage(const RawMesh& m, const std::string& label, bool& left_handed) {
  const Fail fail{m, label};
  Cage c;
  c.name = prim_name(m.path);
  read_tokens(m, c, left_handed, fail);
  read_topology(m, c, left_handed, fail);
  const std::size_t nv = c.num_vertices();
  c.positions.resize(static_cast<Eigen::Index>(nv), 3);
  for (std::size_t k = 0; k < 3 * nv; ++k)
    c.positions(static_cast<Eigen::Index>(k / 3), static_cast<int>(k % 3)) = m.points.values[k];
  read_creases(m, c, fail);
  read_corners_and_holes(m, c, fail);
  try {
    validate_polygon_cage(c);
    // As for OBJ/OFF/PLY: a point on no face carries no surface and makes the Laplacian singular.
    std::vector<bool> used(nv, false);
    for (auto v : c.topology.face_vertices) used[v] = true;
    const auto it = std::find(used.begin(), used.end(), false);
    if (it != used.end())
      throw InputError(
          "point " + std::to_string(it - used.begin()) +
          " belongs to no face (an isolated vertex); every cage vertex must be on a face");
  } catch (const InputError& e) {
    fail(m.line, e.what());
  }
  return c;
}

}  // namespace cagemark::usd
