#include "spectral/digest.h"

#include <cmath>
#include <cstdio>

#include "core/error.h"
#include "core/prf.h"

namespace cagemark {

namespace {

constexpr double kHashQuantum = 1e7;  // values are hashed rounded to 1e-7
constexpr double kEigenvalueTolerance = 1e-6;
constexpr double kProbeTolerance = 1e-6;

std::string number(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.12g", v);
  return buf;
}

std::uint64_t quantised(double v) {
  return static_cast<std::uint64_t>(static_cast<std::int64_t>(std::llround(v * kHashQuantum)));
}

}  // namespace

BasisDigest basis_digest(const SpectralBasis& b, std::size_t count) {
  if (count > b.usable())
    throw UsageError("basis digest of " + std::to_string(count) +
                     " columns requested but the basis has only " + std::to_string(b.usable()) +
                     " non-null columns");
  const auto n = static_cast<Eigen::Index>(b.num_vertices());
  Eigen::VectorXd h(n);
  DetRng rng(kDigestProbeSeed);
  for (Eigen::Index i = 0; i < n; ++i) h[i] = rng.uniform(-1.0, 1.0);

  BasisDigest d;
  Sha256 sha;
  const std::string label = "cagemark-basis-digest-v1";
  sha.update(label.data(), label.size());
  sha.update_u64(count);
  for (std::size_t i = 0; i < count; ++i) {
    const auto col = static_cast<Eigen::Index>(b.null_dimension + i);
    const double lambda = b.eigenvalues[col];
    const double probe = b.vectors.col(col).dot(h);
    d.eigenvalues.push_back(lambda);
    d.probes.push_back(probe);
    sha.update_u64(quantised(lambda));
    sha.update_u64(quantised(probe));
  }
  d.sha256 = to_hex(sha.finish());
  return d;
}

std::string compare_digest(const BasisDigest& expected, const BasisDigest& actual) {
  if (expected.eigenvalues.size() != expected.probes.size() ||
      actual.eigenvalues.size() != actual.probes.size())
    return "malformed basis digest: eigenvalue and probe lists differ in length";
  if (expected.eigenvalues.size() != actual.eigenvalues.size())
    return "basis digest covers " + std::to_string(actual.eigenvalues.size()) +
           " columns but the record expects " + std::to_string(expected.eigenvalues.size());
  for (std::size_t i = 0; i < expected.eigenvalues.size(); ++i) {
    const double le = expected.eigenvalues[i], la = actual.eigenvalues[i];
    if (!(std::abs(le - la) <= kEigenvalueTolerance * (1.0 + std::abs(le))))
      return "spectral basis differs at non-null column " + std::to_string(i) +
             ": eigenvalue expected " + number(le) + ", computed " + number(la);
    const double pe = expected.probes[i], pa = actual.probes[i];
    if (!(std::abs(pe - pa) <= kProbeTolerance))
      return "spectral basis differs at non-null column " + std::to_string(i) + " (eigenvalue " +
             number(la) + "): probe expected " + number(pe) + ", computed " + number(pa);
  }
  return "";
}

}  // namespace cagemark
