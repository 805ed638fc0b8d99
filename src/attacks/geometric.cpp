#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <string>

#include "attacks/attacks.h"
#include "core/error.h"
#include "mesh/mesh.h"

namespace cagemark {

namespace {

constexpr double kPi = 3.14159265358979323846;

void check_positions(const Positions& p, const char* attack) {
  if (!p.allFinite())
    throw InputError(std::string(attack) + ": positions contain NaN or infinite values");
}

void check_amplitude(double E, const char* attack) {
  if (!(E >= 0) || !std::isfinite(E))
    throw UsageError(std::string(attack) +
                     ": the noise amplitude must be a finite number >= 0 "
                     "(a fraction of the bounding-box size), got " +
                     std::to_string(E));
}

// Adds uniform offsets in [lo, hi]·size to every coordinate, row by row, x, y, z.
Positions add_uniform(const Positions& p, double lo, double hi, DetRng& rng) {
  const double size = bounding_box(p).largest_side();
  Positions out = p;
  for (Eigen::Index i = 0; i < out.rows(); ++i)
    for (int c = 0; c < 3; ++c) out(i, c) += rng.uniform(lo * size, hi * size);
  return out;
}

}  // namespace

Positions noise_paper(const Positions& p, double E, DetRng& rng) {
  check_positions(p, "noise");
  check_amplitude(E, "noise");
  return add_uniform(p, 0.0, E, rng);
}

Positions noise_symmetric(const Positions& p, double E, DetRng& rng) {
  check_positions(p, "symmetric noise");
  check_amplitude(E, "symmetric noise");
  return add_uniform(p, -E, E, rng);
}

Positions scale_axes(const Positions& p, double S, DetRng& rng, Eigen::Vector3d* factors) {
  check_positions(p, "scaling");
  if (!(S >= 0 && S < 1))
    throw UsageError(
        "scaling: the maximum relative change S must be in [0, 1) so that every "
        "factor 1 ± S stays positive, got " +
        std::to_string(S));
  Eigen::Vector3d f;
  for (int c = 0; c < 3; ++c) f[c] = rng.uniform(1.0 - S, 1.0 + S);
  if (factors) *factors = f;
  return p * f.asDiagonal();
}

Positions quantize(const Positions& p, int bits) {
  check_positions(p, "quantization");
  if (bits < 1 || bits > 30)
    throw UsageError("quantization: bits must be between 1 and 30, got " + std::to_string(bits));
  const double top = std::ldexp(1.0, bits) - 1.0;  // index of the last level
  Positions out = p;
  for (int c = 0; c < 3; ++c) {
    if (p.rows() == 0) break;
    const double lo = p.col(c).minCoeff(), hi = p.col(c).maxCoeff();
    if (!(hi > lo)) continue;
    const double step = (hi - lo) / top;
    for (Eigen::Index i = 0; i < p.rows(); ++i) {
      const double level = std::min(top, std::floor((p(i, c) - lo) / step + 0.5));
      // The last level is written as hi itself (not lo + top·step, which may round off it), so
      // the range, hence the step, is unchanged and a second pass is the identity.
      out(i, c) = level >= top ? hi : lo + level * step;
    }
  }
  return out;
}

Similarity random_similarity(DetRng& rng, double size) {
  if (!(size >= 0) || !std::isfinite(size))
    throw UsageError("random_similarity: size must be a finite number >= 0, got " +
                     std::to_string(size));
  // Shoemake's subgroup algorithm: a uniform point on the unit 3-sphere.
  const double u1 = rng.uniform01(), u2 = rng.uniform01(), u3 = rng.uniform01();
  const double a = std::sqrt(1.0 - u1), b = std::sqrt(u1);
  const Eigen::Quaterniond q(b * std::cos(2 * kPi * u3), a * std::sin(2 * kPi * u2),
                             a * std::cos(2 * kPi * u2), b * std::sin(2 * kPi * u3));
  Similarity t;
  t.R = q.normalized().toRotationMatrix();
  t.s = std::exp(rng.uniform(std::log(0.5), std::log(2.0)));
  for (int c = 0; c < 3; ++c) t.t[c] = rng.uniform(-size, size);
  return t;
}

}  // namespace cagemark
