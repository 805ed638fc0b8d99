#include "watermark/detection.h"

#include <cmath>

namespace cagemark {

double correlation_percent(std::size_t matched, std::size_t k) {
  if (k == 0) return 0;
  return 100.0 * (2.0 * static_cast<double>(matched) - static_cast<double>(k)) /
         static_cast<double>(k);
}

double false_alarm_probability(std::size_t matched, std::size_t k) {
  if (matched == 0) return 1.0;
  if (matched > k) return 0.0;
  // Sum C(k, j) / 2^k for j >= matched in log space (k <= 64, exact enough in double).
  double total = 0;
  for (std::size_t j = matched; j <= k; ++j) {
    const double lc = std::lgamma(static_cast<double>(k) + 1) -
                      std::lgamma(static_cast<double>(j) + 1) -
                      std::lgamma(static_cast<double>(k - j) + 1);
    total += std::exp(lc - static_cast<double>(k) * std::log(2.0));
  }
  return total > 1.0 ? 1.0 : total;
}

double false_alarm_probability_corrected(double p, std::size_t trials) {
  if (trials <= 1) return p;
  // 1 - (1-p)^n = -expm1(n * log1p(-p))
  const double q = -std::expm1(static_cast<double>(trials) * std::log1p(-p));
  return q > 1.0 ? 1.0 : q;
}

}  // namespace cagemark
