#pragma once
// Shared by the registration tests (test_registration.cpp: fits, nearest points, ICP, plane
// refinement; test_correspondence.cpp: vertex matching, component symmetries): cages read or
// generated without the formats module, random poses, the paper's noise and a mark-like
// displacement, random relabellings.
#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "core/prf.h"
#include "mesh/mesh.h"
#include "registration/transform.h"

namespace cagemark::registration_test {

inline constexpr double kPi = 3.14159265358979323846;

struct Mesh {
  Topology topology;
  Positions positions;
};

// Tiny OBJ reader (v and f lines only) so these tests do not depend on the formats module.
inline Mesh read_obj(const std::string& path) {
  std::ifstream in(path);
  std::vector<double> v;
  Mesh m;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ss(line);
    std::string tag;
    ss >> tag;
    if (tag == "v") {
      double x = 0, y = 0, z = 0;
      ss >> x >> y >> z;
      v.insert(v.end(), {x, y, z});
    } else if (tag == "f") {
      std::uint32_t n = 0;
      for (std::string tok; ss >> tok; ++n)  // "i/t" tokens: stol stops at the slash
        m.topology.face_vertices.push_back(static_cast<std::uint32_t>(std::stol(tok) - 1));
      m.topology.face_sizes.push_back(n);
    }
  }
  m.topology.num_vertices = v.size() / 3;
  m.positions = Eigen::Map<const Positions>(v.data(), static_cast<Eigen::Index>(v.size() / 3), 3);
  return m;
}

inline bool shared_data_present() {
  return std::filesystem::exists(std::string(CAGEMARK_TEST_DATA) +
                                 "/opensubdiv/catmark_bishop.obj");
}
inline Mesh shared_cage(const std::string& name) {
  return read_obj(std::string(CAGEMARK_TEST_DATA) + "/opensubdiv/" + name);
}

// A closed quad cage without symmetries: a 12 × 6 torus whose radii, height and proportions vary
// around it, so that the principal moments are distinct and no rotation maps it onto itself.
inline Mesh generated_cage() {
  const int n = 12, k = 6;
  Mesh m;
  m.topology.num_vertices = n * k;
  m.positions.resize(n * k, 3);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < k; ++j) {
      const double u = 2 * kPi * i / n, v = 2 * kPi * j / k;
      const double R = 2 + 0.4 * std::cos(u) + 0.3 * std::sin(2 * u), r = 0.6 + 0.15 * std::sin(u);
      m.positions.row(i * k + j) << 1.5 * (R + r * std::cos(v)) * std::cos(u),
          (R + r * std::cos(v)) * std::sin(u), 0.8 * r * std::sin(v) + 0.3 * std::cos(u);
      for (int c :
           {i * k + j, ((i + 1) % n) * k + j, ((i + 1) % n) * k + (j + 1) % k, i * k + (j + 1) % k})
        m.topology.face_vertices.push_back(static_cast<std::uint32_t>(c));
      m.topology.face_sizes.push_back(4);
    }
  return m;
}

inline double size_of(const Positions& p) { return bounding_box(p).largest_side(); }

inline Positions random_points(DetRng& rng, int n) {
  Positions p(n, 3);
  for (int i = 0; i < n; ++i)
    for (int c = 0; c < 3; ++c) p(i, c) = rng.uniform(-1.0, 1.0);
  return p;
}

// Random similarity: uniform rotation (normalised Gaussian quaternion), log-uniform scale in
// [0.5, 2], translation up to 3 sizes.
inline Similarity random_pose(DetRng& rng, double size) {
  Similarity t;
  t.R = Eigen::Quaterniond(rng.normal(), rng.normal(), rng.normal(), rng.normal())
            .normalized()
            .toRotationMatrix();
  t.s = std::exp(rng.uniform(std::log(0.5), std::log(2.0)));
  for (int c = 0; c < 3; ++c) t.t[c] = rng.uniform(-3.0, 3.0) * size;
  return t;
}

// The paper's noise attack (section 4.3.1): each coordinate plus a uniform offset in [0, E]·size;
// or, symmetric, zero-mean offsets uniform in [−E, E]·size (twice the spread).
inline Positions with_noise(const Positions& p, double E, DetRng& rng, bool symmetric = false) {
  Positions out = p;
  const double a = E * size_of(p);
  for (Eigen::Index i = 0; i < out.rows(); ++i)
    for (int c = 0; c < 3; ++c) out(i, c) += rng.uniform(symmetric ? -a : 0.0, a);
  return out;
}
inline Positions with_symmetric_noise(const Positions& p, double E, DetRng& rng) {
  return with_noise(p, E, rng, true);
}

// A smooth displacement of amplitude 0.5 % of the size, one period or so across the object.
inline Positions with_mark(const Positions& p) {
  Positions out = p;
  const double s = size_of(p);
  const Eigen::Vector3d c = bounding_box(p).center();
  for (Eigen::Index i = 0; i < p.rows(); ++i) {
    const Eigen::Vector3d q = (p.row(i).transpose() - c) / s;
    out(i, 0) += 0.005 * s * std::sin(9.0 * q.y() + 1.0);
    out(i, 1) += 0.005 * s * std::cos(7.0 * q.z() - 0.5);
    out(i, 2) += 0.005 * s * std::sin(8.0 * q.x() + 5.0 * q.y());
  }
  return out;
}

struct Relabelled {
  Mesh mesh;
  std::vector<std::uint32_t> new_of_old;
};

// Random vertex relabelling, face order and rotation of each face's list (orientation kept).
inline Relabelled relabel(const Mesh& m, DetRng& rng) {
  const std::size_t n = m.topology.num_vertices, nf = m.topology.num_faces();
  auto permutation = [&](std::size_t k) {  // Fisher–Yates
    std::vector<std::uint32_t> perm(k);
    std::iota(perm.begin(), perm.end(), 0u);
    for (std::size_t i = k; i > 1; --i) std::swap(perm[i - 1], perm[rng.below(i)]);
    return perm;
  };
  Relabelled r;
  r.new_of_old = permutation(n);
  const std::vector<std::uint32_t> face_order = permutation(nf);
  const auto off = m.topology.face_offsets();
  r.mesh.topology.num_vertices = n;
  for (std::uint32_t f : face_order) {
    const std::uint32_t k = m.topology.face_sizes[f];
    const std::uint64_t shift = rng.below(k);
    r.mesh.topology.face_sizes.push_back(k);
    for (std::uint32_t i = 0; i < k; ++i)
      r.mesh.topology.face_vertices.push_back(
          r.new_of_old[m.topology.face_vertices[off[f] + (i + shift) % k]]);
  }
  r.mesh.positions.resize(m.positions.rows(), 3);
  for (std::size_t v = 0; v < n; ++v)
    r.mesh.positions.row(r.new_of_old[v]) = m.positions.row(static_cast<Eigen::Index>(v));
  return r;
}

}  // namespace cagemark::registration_test
