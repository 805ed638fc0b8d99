#pragma once
/// \file clock.h
/// Wall-clock timing for reports (timings_ms): milliseconds on the steady clock.
#include <chrono>

namespace cagemark {

using Clock = std::chrono::steady_clock;

/// Milliseconds elapsed since t0.
inline double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

}  // namespace cagemark
