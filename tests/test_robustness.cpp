#include <gtest/gtest.h>

#include <cstdlib>

#include "robustness/bench.h"

using namespace cagemark;

namespace {
BenchConfig small_config() {
  BenchConfig c;
  c.cage_paths = {std::string(CAGEMARK_SOURCE_DIR) + "/samples/blob.obj"};
  c.attacks = {{"noise", {0.005, 0.05}}, {"quantize", {8}}};
  c.trials = 6;
  c.seed = 11;
  return c;
}
const BenchRow& row(const BenchResult& r, const std::string& attack, double strength,
                    const std::string& variant) {
  for (const BenchRow& x : r.rows)
    if (x.attack == attack && x.strength == strength && x.variant == variant) return x;
  throw std::runtime_error("row not found");
}
}  // namespace

TEST(Robustness, BenchRunsAllVariantsAndIsReproducible) {
  BenchConfig c = small_config();
  BenchResult a = run_bench(c);
  ASSERT_EQ(a.rows.size(), 3u * default_variants().size());
  ASSERT_EQ(a.distortion.size(), default_variants().size());
  // Light noise leaves the full scheme intact; ten times the mark's strength does not.
  EXPECT_DOUBLE_EQ(row(a, "noise", 0.005, "lff+conv").mean_correlation, 100.0);
  EXPECT_DOUBLE_EQ(row(a, "quantize", 8, "lff+conv+spread+affine").mean_correlation, 100.0);
  EXPECT_LT(row(a, "noise", 0.05, "simple+repetition").mean_correlation, 90.0);
  // Equal coefficient count for the paper's four variants; spreading uses more.
  const std::size_t m = row(a, "noise", 0.005, "simple+repetition").coefficients;
  EXPECT_EQ(row(a, "noise", 0.005, "lff+conv").coefficients, m);
  EXPECT_GT(row(a, "noise", 0.005, "lff+conv+spread").coefficients, m);
  // Same seed, other thread count: the same numbers.
  c.jobs = 1;
  BenchResult b = run_bench(c);
  EXPECT_EQ(bench_csv(a), bench_csv(b));
  EXPECT_EQ(distortion_csv(a), distortion_csv(b));
  const std::string svg = bench_svg(a, "blob", "noise");
  EXPECT_EQ(svg.rfind("<svg", 0), 0u);
  EXPECT_NE(svg.find("lff+conv+spread+affine"), std::string::npos);
}
