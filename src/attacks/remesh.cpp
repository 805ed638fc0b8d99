// OpenMesh-based attacks of tessellate.h: quadric simplification and isotropic remeshing.
#include <Eigen/Dense>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModNormalFlippingT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>
#include <cmath>
#include <string>
#include <vector>

#include "attacks/tessellate.h"
#include "core/error.h"
#include "mesh/mesh.h"
#include "metrics/closest_point.h"

namespace cagemark {

namespace {

// Double-precision points: OpenMesh's default Vec3f would quantise the mark away.
struct DoubleTraits : public OpenMesh::DefaultTraits {
  typedef OpenMesh::Vec3d Point;
  typedef OpenMesh::Vec3d Normal;
};
using OMesh = OpenMesh::TriMesh_ArrayKernelT<DoubleTraits>;

OMesh to_openmesh(const Cage& tri) {
  OMesh m;
  std::vector<OMesh::VertexHandle> vh;
  vh.reserve(tri.topology.num_vertices);
  for (Eigen::Index v = 0; v < tri.positions.rows(); ++v)
    vh.push_back(
        m.add_vertex(OMesh::Point(tri.positions(v, 0), tri.positions(v, 1), tri.positions(v, 2))));
  for (std::size_t f = 0; f < tri.topology.num_faces(); ++f) {
    const std::uint32_t* i = tri.topology.face_vertices.data() + 3 * f;
    if (!m.add_face(vh[i[0]], vh[i[1]], vh[i[2]]).is_valid())
      throw InputError(
          "the mesh is not a manifold triangle mesh (OpenMesh refused face " + std::to_string(f) +
          "); simplification and remeshing need an edge-manifold, consistently oriented mesh");
  }
  return m;
}

// Back to a Cage, dropping deleted elements and vertices no face uses.
Cage from_openmesh(OMesh& m, const Cage& like) {
  m.garbage_collection();
  Cage out;
  out.name = like.name;
  out.tags.scheme = like.tags.scheme;
  out.tags.scheme_given = like.tags.scheme_given;
  out.tags.boundary = like.tags.boundary;
  std::vector<std::uint32_t> id(m.n_vertices(), UINT32_MAX);
  std::uint32_t next = 0;
  for (auto f : m.faces())
    for (auto v : m.fv_range(f))
      if (id[static_cast<std::size_t>(v.idx())] == UINT32_MAX)
        id[static_cast<std::size_t>(v.idx())] = next++;
  out.topology.num_vertices = next;
  out.positions.resize(next, 3);
  for (auto v : m.vertices()) {
    const std::uint32_t i = id[static_cast<std::size_t>(v.idx())];
    if (i == UINT32_MAX) continue;
    const auto& p = m.point(v);
    out.positions.row(i) << p[0], p[1], p[2];
  }
  for (auto f : m.faces()) {
    out.topology.face_sizes.push_back(3);
    for (auto v : m.fv_range(f))
      out.topology.face_vertices.push_back(id[static_cast<std::size_t>(v.idx())]);
  }
  return out;
}

double length(const OMesh& m, OMesh::EdgeHandle e) { return m.calc_edge_length(e); }

void split_long(OMesh& m, double high) {
  const std::size_t ne = m.n_edges();  // new edges from splits are not revisited this round
  for (std::size_t i = 0; i < ne; ++i) {
    const OMesh::EdgeHandle e(static_cast<int>(i));
    if (m.status(e).deleted() || length(m, e) <= high) continue;
    const auto h = m.halfedge_handle(e, 0);
    const OMesh::Point mid =
        0.5 * (m.point(m.from_vertex_handle(h)) + m.point(m.to_vertex_handle(h)));
    m.split(e, mid);
  }
}

void collapse_short(OMesh& m, double low, double high) {
  for (std::size_t i = 0; i < m.n_edges(); ++i) {
    const OMesh::EdgeHandle e(static_cast<int>(i));
    if (m.status(e).deleted() || m.is_boundary(e) || length(m, e) >= low) continue;
    for (int side = 0; side < 2; ++side) {
      const auto h = m.halfedge_handle(e, side);
      const auto from = m.from_vertex_handle(h), to = m.to_vertex_handle(h);
      if (m.is_boundary(from) || !m.is_collapse_ok(h)) continue;
      // Refuse collapses that would create an edge longer than `high` (they would be split again).
      bool too_long = false;
      for (auto n : m.vv_range(from))
        if ((m.point(n) - m.point(to)).norm() > high) too_long = true;
      if (too_long) continue;
      m.collapse(h);
      break;
    }
  }
  m.garbage_collection();
}

int deviation(const OMesh& m, OMesh::VertexHandle v, int delta) {
  const int target = m.is_boundary(v) ? 4 : 6;
  return std::abs(static_cast<int>(m.valence(v)) + delta - target);
}

void flip_to_valence(OMesh& m) {
  for (auto e : m.edges()) {
    if (m.is_boundary(e) || !m.is_flip_ok(e)) continue;
    const auto h0 = m.halfedge_handle(e, 0), h1 = m.halfedge_handle(e, 1);
    const auto a = m.to_vertex_handle(h0), b = m.to_vertex_handle(h1);
    const auto c = m.to_vertex_handle(m.next_halfedge_handle(h0)),
               d = m.to_vertex_handle(m.next_halfedge_handle(h1));
    const int before =
        deviation(m, a, 0) + deviation(m, b, 0) + deviation(m, c, 0) + deviation(m, d, 0);
    const int after =
        deviation(m, a, -1) + deviation(m, b, -1) + deviation(m, c, 1) + deviation(m, d, 1);
    if (after < before) m.flip(e);
  }
}

void relax_and_project(OMesh& m, const TriangleIndex& surface) {
  m.update_face_normals();
  m.update_vertex_normals();
  std::vector<OMesh::Point> next(m.n_vertices());
  for (auto v : m.vertices()) {
    next[static_cast<std::size_t>(v.idx())] = m.point(v);
    if (m.is_boundary(v)) continue;
    OMesh::Point c(0, 0, 0);
    int k = 0;
    for (auto n : m.vv_range(v)) {
      c += m.point(n);
      ++k;
    }
    if (k == 0) continue;
    c /= k;
    const OMesh::Normal n = m.normal(v);
    const OMesh::Point d = c - m.point(v);
    // Tangential part only: the normal part would shrink the surface like smoothing does.
    const OMesh::Point moved = m.point(v) + (d - OpenMesh::dot(d, n) * n);
    const auto hit = surface.closest(Eigen::Vector3d(moved[0], moved[1], moved[2]));
    next[static_cast<std::size_t>(v.idx())] =
        OMesh::Point(hit.point.x(), hit.point.y(), hit.point.z());
  }
  for (auto v : m.vertices()) m.set_point(v, next[static_cast<std::size_t>(v.idx())]);
}

/// Moves the vertex a collapse keeps to the point that minimises the sum of its and the
/// removed vertex's plane quadrics (Garland & Heckbert 1997), as Blender's decimate and most
/// DCC decimators place it: every vertex of the result may then sit off the input's vertices.
/// A binary module (it never vetoes a collapse; ModQuadricT ranks them). Where the quadric is
/// singular (flat or straight regions) or its optimum lies farther than the collapsed edge, the
/// kept vertex stays where it is.
template <class MeshT>
class ModOptimalPlacementT : public OpenMesh::Decimater::ModBaseT<MeshT> {
 public:
  DECIMATING_MODULE(ModOptimalPlacementT, MeshT, OptimalPlacement);
  explicit ModOptimalPlacementT(MeshT& m) : Base(m, true) { m.add_property(q_); }
  ~ModOptimalPlacementT() override { Base::mesh().remove_property(q_); }

  void initialize() override {
    MeshT& m = Base::mesh();
    for (auto v : m.vertices()) m.property(q_, v).clear();
    for (auto f : m.faces()) {
      auto fv = m.cfv_iter(f);
      const auto p0 = m.point(*fv), p1 = m.point(*(++fv)), p2 = m.point(*(++fv));
      OpenMesh::Vec3d n = OpenMesh::cross(p1 - p0, p2 - p0);
      const double area = n.norm();
      if (!(area > 0)) continue;
      n /= area;
      OpenMesh::Geometry::QuadricT<double> q(n[0], n[1], n[2], -OpenMesh::dot(n, p0));
      q *= area;
      for (auto v : m.fv_range(f)) m.property(q_, v) += q;
    }
  }

  float collapse_priority(const CollapseInfo&) override { return Base::LEGAL_COLLAPSE; }

  void postprocess_collapse(const CollapseInfo& ci) override {
    MeshT& m = Base::mesh();
    auto& q = m.property(q_, ci.v1);
    q += m.property(q_, ci.v0);
    Eigen::Matrix3d A;
    A << q.a(), q.b(), q.c(), q.b(), q.e(), q.f(), q.c(), q.f(), q.h();
    const Eigen::Vector3d rhs(-q.d(), -q.g(), -q.i());
    const Eigen::FullPivLU<Eigen::Matrix3d> lu(A);
    if (lu.rank() < 3) return;
    const Eigen::Vector3d x = lu.solve(rhs);
    const auto p1 = m.point(ci.v1);
    const double edge = (ci.p1 - ci.p0).norm();
    if (!x.allFinite() || (x - Eigen::Vector3d(p1[0], p1[1], p1[2])).norm() > edge) return;
    m.set_point(ci.v1, typename MeshT::Point(x[0], x[1], x[2]));
  }

 private:
  OpenMesh::VPropHandleT<OpenMesh::Geometry::QuadricT<double>> q_;
};

Cage decimate(const Cage& mesh, std::size_t target_vertices, bool optimal_placement) {
  if (target_vertices < 4) throw UsageError("simplification needs a target of at least 4 vertices");
  const Cage tri = triangulate_mesh(mesh);
  OMesh m = to_openmesh(tri);
  m.request_vertex_status();
  m.request_edge_status();
  m.request_face_status();
  m.request_face_normals();
  m.update_face_normals();
  OpenMesh::Decimater::DecimaterT<OMesh> dec(m);
  OpenMesh::Decimater::ModQuadricT<OMesh>::Handle quadric;
  OpenMesh::Decimater::ModNormalFlippingT<OMesh>::Handle no_flip;
  ModOptimalPlacementT<OMesh>::Handle placement;
  dec.add(quadric);
  dec.add(no_flip);
  if (optimal_placement) dec.add(placement);
  dec.module(quadric).unset_max_err();
  if (!dec.initialize()) throw InternalError("OpenMesh's decimater could not be initialised");
  if (target_vertices < m.n_vertices()) dec.decimate_to(target_vertices);
  return from_openmesh(m, mesh);
}

}  // namespace

Cage simplify_mesh_placed(const Cage& mesh, std::size_t target_vertices) {
  return decimate(mesh, target_vertices, /*optimal_placement=*/true);
}

Cage simplify_mesh(const Cage& mesh, std::size_t target_vertices) {
  return decimate(mesh, target_vertices, /*optimal_placement=*/false);
}

Cage remesh_mesh(const Cage& mesh, double target_edge, int iterations) {
  if (iterations < 1) throw UsageError("remeshing needs at least one iteration");
  const Cage tri = triangulate_mesh(mesh);
  const double L = target_edge > 0 ? target_edge : mean_edge_length(tri.topology, tri.positions);
  if (!(L > 0)) throw InputError("the mesh has no edge of positive length; it cannot be remeshed");
  const TriangleIndex surface(tri.positions, fan_triangulate(tri.topology), /*accelerate=*/true);
  OMesh m = to_openmesh(tri);
  m.request_vertex_status();
  m.request_edge_status();
  m.request_face_status();
  m.request_face_normals();
  m.request_vertex_normals();
  const double high = 4.0 / 3.0 * L, low = 4.0 / 5.0 * L;
  for (int it = 0; it < iterations; ++it) {
    split_long(m, high);
    collapse_short(m, low, high);
    flip_to_valence(m);
    relax_and_project(m, surface);
  }
  return from_openmesh(m, mesh);
}

}  // namespace cagemark
