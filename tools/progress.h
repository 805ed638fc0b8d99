#pragma once
/// \file progress.h
/// A one-line progress bar on stderr, drawn only when stderr is a terminal (never in logs or
/// when the CLI runs in-process under tests).
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <string>

namespace cagemark {

class ProgressBar {
 public:
  ProgressBar(std::ostream& err, std::string label)
      : err_(err),
        label_(std::move(label)),
        on_(&err == &std::cerr && ::isatty(2)),
        t0_(std::chrono::steady_clock::now()) {}
  ~ProgressBar() {
    if (on_ && drawn_) err_ << "\n" << std::flush;
  }
  /// `extra`: short counters shown after the bar (e.g. "12 detected, 1 error").
  void update(std::size_t done, std::size_t total, const std::string& extra = "") {
    if (!on_) return;
    const auto now = std::chrono::steady_clock::now();
    // At most ~20 redraws a second, but always the last one.
    if (done < total && now - last_ < std::chrono::milliseconds(50)) return;
    last_ = now;
    const double s = std::chrono::duration<double>(now - t0_).count();
    const int width = 30;
    const int fill = total ? static_cast<int>(width * done / total) : width;
    char rate[32];
    std::snprintf(rate, sizeof rate, "%.1f/s", s > 0 ? static_cast<double>(done) / s : 0.0);
    err_ << "\r" << label_ << " [" << std::string(static_cast<std::size_t>(fill), '#')
         << std::string(static_cast<std::size_t>(width - fill), '.') << "] " << done << "/" << total
         << " " << rate << (extra.empty() ? "" : "  " + extra) << "\x1b[K" << std::flush;
    drawn_ = true;
  }

 private:
  std::ostream& err_;
  std::string label_;
  bool on_, drawn_ = false;
  std::chrono::steady_clock::time_point t0_, last_{};
};

}  // namespace cagemark
