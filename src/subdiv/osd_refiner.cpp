#include "subdiv/osd_refiner.h"

#include <opensubdiv/far/error.h>
#include <opensubdiv/far/topologyDescriptor.h>
#include <opensubdiv/sdc/crease.h>

#include <algorithm>
#include <cmath>
#include <mutex>
#include <string>
#include <vector>

#include "core/error.h"
#include "mesh/mesh.h"
#include "subdiv/subdivide.h"

namespace cagemark::subdiv_detail {
namespace {

// OpenSubdiv reports problems through process-wide callbacks whose default prints to stdout
// (and exits on FAR_FATAL_ERROR). Library code must not print, so we install callbacks once that
// keep the last messages per thread; make_refiner turns them into an InputError.
thread_local std::string t_osd_messages;

void on_osd_error(Far::ErrorType, const char* message) {
  if (!t_osd_messages.empty()) t_osd_messages += "; ";
  t_osd_messages += message ? message : "(no message)";
}
void on_osd_warning(const char*) {
  // Warnings (e.g. non-manifold topology handled by OpenSubdiv) are not failures: drop them.
}

void install_callbacks() {
  static std::once_flag once;
  std::call_once(once, [] {
    Far::SetErrorCallback(&on_osd_error);
    Far::SetWarningCallback(&on_osd_warning);
  });
}

Sdc::SchemeType to_osd(Scheme s) {
  switch (s) {
    case Scheme::CatmullClark:
      return Sdc::SCHEME_CATMARK;
    case Scheme::Loop:
      return Sdc::SCHEME_LOOP;
    case Scheme::Bilinear:
      return Sdc::SCHEME_BILINEAR;
  }
  throw InternalError("unknown subdivision scheme value");
}

Sdc::Options::VtxBoundaryInterpolation to_osd(BoundaryInterpolation b) {
  switch (b) {
    case BoundaryInterpolation::None:
      return Sdc::Options::VTX_BOUNDARY_NONE;
    case BoundaryInterpolation::EdgeOnly:
      return Sdc::Options::VTX_BOUNDARY_EDGE_ONLY;
    case BoundaryInterpolation::EdgeAndCorner:
      return Sdc::Options::VTX_BOUNDARY_EDGE_AND_CORNER;
  }
  throw InternalError("unknown boundary interpolation value");
}

// OpenSubdiv stores sharpness as float and treats >= 10 as infinitely sharp; clamping keeps huge
// values (e.g. 1e30 from a file) from overflowing the float conversion.
float osd_sharpness(double s) {
  return static_cast<float>(std::min(s, double(Sdc::Crease::SHARPNESS_INFINITE)));
}

void check_sharpness(double s, const std::string& what) {
  if (!std::isfinite(s) || s < 0)
    throw InputError(what + " has sharpness " + std::to_string(s) +
                     "; it must be a finite number >= 0 (10 or more is infinitely sharp)");
}

}  // namespace

void check_request(const Cage& cage, int level, bool limit) {
  if (level < 0 || level > kMaxRefinementLevel)
    throw UsageError("subdivision level " + std::to_string(level) +
                     " is out of range; it must be 0.." + std::to_string(kMaxRefinementLevel));
  if (limit && level == 0 && cage.tags.scheme == Scheme::CatmullClark)
    for (auto s : cage.topology.face_sizes)
      if (s != 4)
        throw UsageError(
            "Catmull-Clark limit positions at level 0 need an all-quad cage (the limit "
            "masks assume quads); ask for level 1 or more");
}

void check_cage_topology(const Cage& cage) {
  const Topology& t = cage.topology;
  const std::size_t nv = t.num_vertices;
  if (nv == 0 || t.num_faces() == 0)
    throw InputError("cage has no vertices or no faces; subdivision needs at least one face");
  std::size_t total = 0;
  for (std::size_t f = 0; f < t.num_faces(); ++f) {
    if (t.face_sizes[f] < 3)
      throw InputError("face " + std::to_string(f) + " has " + std::to_string(t.face_sizes[f]) +
                       " vertices; every face needs at least 3");
    if (cage.tags.scheme == Scheme::Loop && t.face_sizes[f] != 3)
      throw InputError("face " + std::to_string(f) + " has " + std::to_string(t.face_sizes[f]) +
                       " vertices but the Loop scheme needs triangles only; use Catmull-Clark or "
                       "triangulate the cage");
    total += t.face_sizes[f];
  }
  if (total != t.face_vertices.size())
    throw InputError("face sizes add up to " + std::to_string(total) +
                     " corners but the topology lists " + std::to_string(t.face_vertices.size()) +
                     " face vertices; they must match");
  std::size_t at = 0;
  for (std::size_t f = 0; f < t.num_faces(); ++f) {
    const std::uint32_t* fv = t.face_vertices.data() + at;
    for (std::uint32_t i = 0; i < t.face_sizes[f]; ++i) {
      if (fv[i] >= nv)
        throw InputError("face " + std::to_string(f) + " references vertex " +
                         std::to_string(fv[i]) + " but the cage has only " + std::to_string(nv) +
                         " vertices");
      for (std::uint32_t j = 0; j < i; ++j)
        if (fv[j] == fv[i])
          throw InputError("face " + std::to_string(f) + " lists vertex " + std::to_string(fv[i]) +
                           " twice; subdivision needs faces with distinct corners");
    }
    at += t.face_sizes[f];
  }
  const auto edges = cage.tags.creases.empty() ? decltype(unique_edges(t)){} : unique_edges(t);
  for (const Crease& c : cage.tags.creases) {
    const std::string name = "crease (" + std::to_string(c.v0) + ", " + std::to_string(c.v1) + ")";
    const auto key = std::make_pair(std::min(c.v0, c.v1), std::max(c.v0, c.v1));
    if (c.v0 == c.v1 || !std::binary_search(edges.begin(), edges.end(), key))
      throw InputError(name + " is not an edge of the cage; crease tags must name existing edges");
    check_sharpness(c.sharpness, name);
  }
  for (const Corner& c : cage.tags.corners) {
    if (c.v >= nv)
      throw InputError("corner tag references vertex " + std::to_string(c.v) +
                       " but the cage has only " + std::to_string(nv) + " vertices");
    check_sharpness(c.sharpness, "corner at vertex " + std::to_string(c.v));
  }
  for (std::uint32_t h : cage.tags.holes)
    if (h >= t.num_faces())
      throw InputError("hole tag references face " + std::to_string(h) + " but the cage has only " +
                       std::to_string(t.num_faces()) + " faces");
}

std::unique_ptr<Far::TopologyRefiner> make_refiner(const Cage& cage, int level,
                                                   bool full_topology) {
  check_request(cage, level, false);
  check_cage_topology(cage);
  install_callbacks();
  const Topology& t = cage.topology;

  // TopologyDescriptor wants int/float arrays; keep them alive until Create returns.
  std::vector<int> sizes(t.face_sizes.begin(), t.face_sizes.end());
  std::vector<Far::Index> verts(t.face_vertices.begin(), t.face_vertices.end());
  std::vector<Far::Index> crease_pairs;
  std::vector<float> crease_weights;
  for (const Crease& c : cage.tags.creases) {
    crease_pairs.push_back(static_cast<Far::Index>(c.v0));
    crease_pairs.push_back(static_cast<Far::Index>(c.v1));
    crease_weights.push_back(osd_sharpness(c.sharpness));
  }
  std::vector<Far::Index> corner_verts;
  std::vector<float> corner_weights;
  for (const Corner& c : cage.tags.corners) {
    corner_verts.push_back(static_cast<Far::Index>(c.v));
    corner_weights.push_back(osd_sharpness(c.sharpness));
  }
  std::vector<Far::Index> holes(cage.tags.holes.begin(), cage.tags.holes.end());

  Far::TopologyDescriptor desc;
  desc.numVertices = static_cast<int>(t.num_vertices);
  desc.numFaces = static_cast<int>(t.num_faces());
  desc.numVertsPerFace = sizes.data();
  desc.vertIndicesPerFace = verts.data();
  desc.numCreases = static_cast<int>(crease_weights.size());
  desc.creaseVertexIndexPairs = crease_pairs.data();
  desc.creaseWeights = crease_weights.data();
  desc.numCorners = static_cast<int>(corner_weights.size());
  desc.cornerVertexIndices = corner_verts.data();
  desc.cornerWeights = corner_weights.data();
  desc.numHoles = static_cast<int>(holes.size());
  desc.holeIndices = holes.data();

  Sdc::Options sdc;
  sdc.SetVtxBoundaryInterpolation(to_osd(cage.tags.boundary));
  sdc.SetTriangleSubdivision(cage.tags.smooth_triangles ? Sdc::Options::TRI_SUB_SMOOTH
                                                        : Sdc::Options::TRI_SUB_CATMARK);
  using Factory = Far::TopologyRefinerFactory<Far::TopologyDescriptor>;
  t_osd_messages.clear();
  std::unique_ptr<Far::TopologyRefiner> refiner(
      Factory::Create(desc, Factory::Options(to_osd(cage.tags.scheme), sdc)));
  if (!refiner)
    throw InputError("OpenSubdiv refused the cage topology (" +
                     (t_osd_messages.empty() ? std::string("no reason given") : t_osd_messages) +
                     "); the cage needs manifold-compatible polygon faces");
  if (level > 0) {
    Far::TopologyRefiner::UniformOptions opts(level);
    opts.fullTopologyInLastLevel = full_topology;
    refiner->RefineUniform(opts);
    if (!t_osd_messages.empty())
      throw InputError("OpenSubdiv could not refine the cage: " + t_osd_messages);
  }
  return refiner;
}

Topology last_level_topology(const Far::TopologyRefiner& refiner) {
  const Far::TopologyLevel& lv = refiner.GetLevel(refiner.GetMaxLevel());
  Topology out;
  out.num_vertices = static_cast<std::size_t>(lv.GetNumVertices());
  out.face_sizes.reserve(static_cast<std::size_t>(lv.GetNumFaces()));
  out.face_vertices.reserve(static_cast<std::size_t>(lv.GetNumFaces()) * 4);
  for (int f = 0; f < lv.GetNumFaces(); ++f) {
    // Child faces inherit their parent's hole tag, so removing them here removes the hole.
    if (lv.IsFaceHole(f)) continue;
    Far::ConstIndexArray fv = lv.GetFaceVertices(f);
    out.face_sizes.push_back(static_cast<std::uint32_t>(fv.size()));
    for (const int v : fv) out.face_vertices.push_back(static_cast<std::uint32_t>(v));
  }
  return out;
}

}  // namespace cagemark::subdiv_detail
