#include "attacks/registry.h"

#include "attacks/attacks.h"
#include "core/error.h"
#include "mesh/mesh.h"

namespace cagemark {

const std::vector<AttackSpec>& attack_specs() {
  using V = AttackValue;
  using K = AttackKind;
  static const std::vector<AttackSpec> specs = {
      {K::Noise,
       "noise",
       "Paper Sec. 4.3.1 noise: each coordinate + uniform [0, E] x bbox side",
       V::Real,
       0,
       1,
       {0.005, 0.01, 0.015, 0.02, 0.025, 0.03},
       "noise E (each coordinate + U[0,E] x bbox side)"},
      {K::NoiseSym,
       "noise-sym",
       "Benchmark noise (Wang et al. 2010): each coordinate + uniform [-E, E] x bbox side",
       V::Real,
       0,
       1,
       {0.0025, 0.005, 0.0075, 0.01, 0.0125, 0.015},
       "symmetric noise E (U[-E,E] x bbox side)"},
      {K::Scale,
       "scale",
       "Non-uniform scaling: each axis x uniform [1-S, 1+S]",
       V::Real,
       0,
       0.99,
       {0.05, 0.1, 0.15, 0.2, 0.25, 0.3},
       "non-uniform scaling S (axes x U[1-S,1+S])"},
      {K::Quantize,
       "quantize",
       "Quantise each axis to B bits over its bbox extent",
       V::Integer,
       1,
       30,
       {10, 9, 8, 7, 6, 5, 4},
       "quantisation (bits per axis)"},
      {K::Similarity,
       "similarity",
       "Random rotation, uniform scale in [0.5, 2] and translation",
       V::None,
       0,
       0,
       {}},
      {K::Reorder,
       "reorder",
       "Random relabelling of vertices, face order and face rotation",
       V::None,
       0,
       0,
       {}},
      {K::Draco,
       "draco",
       "Draco compress + decompress (edgebreaker, Q position bits): triangulated, reordered, "
       "duplicates merged",
       V::Integer,
       1,
       30,
       {}},
      {K::Subdivide,
       "subdivide",
       "N uniform subdivision steps with the cage's scheme and tags (OpenSubdiv); the result has "
       "no tags",
       V::Integer,
       1,
       6,
       {}},
      {K::Triangulate,
       "triangulate",
       "Split quads along their shorter diagonal, fan n-gons",
       V::None,
       0,
       0,
       {}},
      {K::Simplify,
       "simplify",
       "Quadric simplification (OpenMesh) to a fraction R of the vertices",
       V::Real,
       0,
       1,
       {}},
      {K::SimplifyTo,
       "simplify-to",
       "Quadric simplification (OpenMesh) to V vertices",
       V::Integer,
       4,
       1 << 30,
       {}},
      {K::Smooth,
       "smooth",
       "N iterations of uniform Laplacian smoothing, lambda = 0.5 (borders along themselves)",
       V::Integer,
       0,
       10000,
       {}},
      {K::Remesh,
       "remesh",
       "Isotropic remeshing (split/collapse/flip/relax, 5 rounds, projected back) at the mean edge "
       "length",
       V::None,
       0,
       0,
       {}},
      {K::Symmetrise,
       "symmetrise",
       "Average the cage over its symmetry group (rotations, reflections), each vertex within T x "
       "bbox side of "
       "its image (a mark breaks symmetry by 1-2 %: T = 0.02); after --noise-sym the noise lands "
       "in the "
       "group-invariant band",
       V::Real,
       0,
       0.5,
       {}},
  };
  return specs;
}

const AttackSpec& attack_spec(AttackKind kind) {
  for (const AttackSpec& s : attack_specs())
    if (s.kind == kind) return s;
  throw InternalError("attack kind without a spec");
}

const AttackSpec* find_attack(const std::string& name) {
  for (const AttackSpec& s : attack_specs())
    if (name == s.name) return &s;
  return nullptr;
}

std::vector<const AttackSpec*> bench_attacks() {
  std::vector<const AttackSpec*> v;
  for (const AttackSpec& s : attack_specs())
    if (!s.bench_strengths.empty()) v.push_back(&s);
  return v;
}

std::string attack_flags() {
  std::string s;
  for (const AttackSpec& a : attack_specs()) s += (s.empty() ? "--" : ", --") + std::string(a.name);
  return s;
}

std::string attack_json_name(const AttackSpec& spec) {
  std::string n = spec.name;
  for (char& c : n)
    if (c == '-') c = '_';
  return n;
}

bool moves_positions_only(AttackKind kind) {
  return kind == AttackKind::Noise || kind == AttackKind::NoiseSym || kind == AttackKind::Scale ||
         kind == AttackKind::Quantize || kind == AttackKind::Similarity;
}

Positions attack_positions(AttackKind kind, double value, const Positions& p, DetRng& rng,
                           double* similarity_scale) {
  switch (kind) {
    case AttackKind::Noise:
      return noise_paper(p, value, rng);
    case AttackKind::NoiseSym:
      return noise_symmetric(p, value, rng);
    case AttackKind::Scale:
      return scale_axes(p, value, rng);
    case AttackKind::Quantize:
      return quantize(p, static_cast<int>(value));
    case AttackKind::Similarity: {
      const Similarity t = random_similarity(rng, bounding_box(p).largest_side());
      if (similarity_scale) *similarity_scale = t.s;
      return t.apply(p);
    }
    default:
      throw InternalError(std::string("attack '") + attack_spec(kind).name +
                          "' changes the connectivity");
  }
}

}  // namespace cagemark
