#pragma once
/// \file signature.h
/// Compact shape signatures that find a suspect's candidate records without trying every
/// record: numbers that stay (nearly) the same under what a marked asset goes through on its
/// way to a suspect — vertex relabelling, rotation/translation/uniform scale, noise,
/// quantisation, Draco (triangulation, welding), and subdivision or tessellation.
///
/// - SurfaceSignature: area-weighted moments of the surface (its triangles), so they do not
///   depend on how densely or in which order the surface is sampled by vertices. Invariant to
///   similarity transforms by construction (ratios of central moments).
/// - VertexSignature: affine-invariant moments of the vertex set (Mardia's multivariate
///   skewness and kurtosis) plus the vertex/face counts: finds same-topology copies even after
///   non-uniform scaling, which changes every surface ratio.
///
/// A record's cage is indexed by several SurfaceSignatures: of the cage itself and of its
/// subdivided surfaces (levels 1, 2 and the limit), because a tessellated suspect looks like
/// the smooth surface, not like the cage (a cube cage subdivides towards a sphere).
#include <array>
#include <cstddef>
#include <string>
#include <vector>

#include "mesh/cage.h"

namespace cagemark {

constexpr std::size_t kSignatureDims = 4;

/// Similarity-invariant surface descriptors, all dimensionless:
/// f[0] = λ2/λ1, f[1] = λ3/λ1 — eigenvalue ratios of the surface's covariance (λ1 ≥ λ2 ≥ λ3);
/// f[2] = E[r⁴] / E[r²]² — radial kurtosis, r = distance to the surface centroid;
/// f[3] = ‖E[r²·(x − c)]‖ / E[r²]^1.5 — radial-weighted dipole (0 for centrally symmetric shapes).
/// Expectations are over the surface with area weights, computed exactly per triangle (Radon's
/// 7-point rule, exact for degree 5).
struct SurfaceSignature {
  std::array<double, kSignatureDims> f{};
  double area = 0;  ///< surface area, model units² (informative; not invariant)
};

/// Signature of a polygon surface: faces are fan-triangulated. Throws InputError when the
/// surface has no area (no faces, or all degenerate) or non-finite coordinates.
SurfaceSignature surface_signature(const Topology& t, const Positions& p);

/// Affine-invariant vertex-set descriptors plus counts.
struct VertexSignature {
  std::size_t vertices = 0, faces = 0;
  bool valid = false;   ///< false when the vertices are (nearly) coplanar: no whitening exists
  double skewness = 0;  ///< Mardia's b1 = Σ_abc (mean y_a y_b y_c)², y whitened vertices
  double kurtosis = 0;  ///< Mardia's b2 = mean ‖y‖⁴ (15 for a 3-D normal cloud)
};
VertexSignature vertex_signature(const Topology& t, const Positions& p);

/// A signature of one version of a reference cage's surface.
struct LevelSignature {
  std::string level;  ///< "cage", "1", "2" or "limit"
  SurfaceSignature signature;
};

/// Signatures of the cage and of its subdivided surfaces at levels 1 and 2 and the limit (the
/// limit positions of the level-2 vertices), each only when its face count stays under
/// `max_faces` (dense cages look like their own tessellation anyway). Levels OpenSubdiv refuses
/// for this cage are left out; the cage's own signature is always there.
std::vector<LevelSignature> reference_signatures(const Cage& cage, std::size_t max_faces = 400000);

/// Search half-widths around a suspect's signature (absolute, per dimension). Measured in
/// tests/test_registry.cpp on the samples and 14 OpenSubdiv cages: relabelling + similarity,
/// noise 0.002, 10-bit quantisation and Draco at 11 bits move a cage's signature by at most 0.012
/// (an open, strongly non-planar quad cage whose quads are split along the other diagonal), so
/// `cage` leaves a factor 2; tessellations (levels 1–3, refined or limit) sit within 0.031 of
/// the nearest indexed level, inside `subdivided`.
struct SignatureTolerance {
  std::array<double, kSignatureDims> cage{0.025, 0.025, 0.025, 0.025};
  std::array<double, kSignatureDims> subdivided{0.04, 0.04, 0.04, 0.04};
  /// The subdivided levels are searched only for suspects with at least this many times the
  /// cage's vertex count (a tessellation is denser than its cage); a suspect of about the cage's
  /// size is matched against the cage's own signature only.
  double subdivided_vertex_ratio = 1.5;
  double kurtosis_relative = 0.03;  ///< |Δb2| / b2
  double skewness_absolute = 0.05;  ///< |Δb1| (+ 3 % of b1)
};

/// Distance between two surface signatures in units of `half_widths` (max norm): <= 1 means
/// inside the search box.
double signature_distance(const SurfaceSignature& a, const SurfaceSignature& b,
                          const std::array<double, kSignatureDims>& half_widths);

}  // namespace cagemark
