#pragma once
/// \file bench_command.h
/// `cagemark bench`: runs the robustness bench and writes CSV + SVG figures into a folder.
#include <cstdint>
#include <ostream>
#include <string>
#include <vector>

namespace cagemark {

struct BenchArgs {
  std::vector<std::string> cages;
  std::string out_dir = "results/robustness";
  std::size_t trials = 100;
  std::uint64_t seed = 2007;
  int jobs = 0;
  std::vector<std::string> attacks;  ///< empty = all
  std::size_t bits = 32;
  double alpha = 0.005;
};

int run_bench_command(const BenchArgs& a, std::ostream& out, std::ostream& err);

}  // namespace cagemark
