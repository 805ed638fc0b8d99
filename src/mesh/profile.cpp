#include "mesh/profile.h"

#include <algorithm>
#include <cmath>

namespace cagemark {

std::vector<double> radial_profile(const Positions& p) {
  std::vector<double> out(32, 0.0);
  if (p.rows() < 2) return out;
  const Eigen::RowVector3d c = p.colwise().mean();
  std::vector<double> r(static_cast<std::size_t>(p.rows()));
  double ms = 0;
  for (Eigen::Index i = 0; i < p.rows(); ++i) {
    r[static_cast<std::size_t>(i)] = (p.row(i) - c).norm();
    ms += r[static_cast<std::size_t>(i)] * r[static_cast<std::size_t>(i)];
  }
  const double rms = std::sqrt(ms / static_cast<double>(r.size()));
  if (!(rms > 0)) return out;
  std::sort(r.begin(), r.end());
  for (std::size_t q = 0; q < out.size(); ++q)
    out[q] = r[(q * 2 + 1) * (r.size() - 1) / (2 * out.size())] / rms;
  return out;
}

}  // namespace cagemark
