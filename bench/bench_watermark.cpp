// Google Benchmark of the watermark on cages of ~100, ~1k, ~10k and ~100k vertices (torus
// grids with a bump, the worst case for eigenvalue multiplicity): the whole preparation
// (normalisation + spectral basis + plan), insertion (Eq. 17 through the basis) and extraction
// (coefficients, Eq. 18–19, soft Viterbi). Run: build/bench/bench_watermark
#include <benchmark/benchmark.h>

#include <cmath>

#include "core/prf.h"
#include "watermark/mark.h"

namespace {

using namespace cagemark;

Cage torus(int nu, int nv) {
  Cage c;
  c.topology.num_vertices = static_cast<std::size_t>(nu * nv);
  c.positions.resize(nu * nv, 3);
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      const double u = 6.283185307179586 * i / nu, v = 6.283185307179586 * j / nv;
      const double r = 0.35 * (1 + 0.2 * std::cos(3 * u) * std::sin(v));
      c.positions.row(i * nv + j) << (1 + r * std::cos(v)) * std::cos(u),
          (1 + r * std::cos(v)) * std::sin(u), r * std::sin(v) + 0.1 * std::cos(u);
    }
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      c.topology.face_sizes.push_back(4);
      for (auto [a, b] : {std::pair{i, j}, {i + 1, j}, {i + 1, j + 1}, {i, j + 1}})
        c.topology.face_vertices.push_back(static_cast<std::uint32_t>((a % nu) * nv + (b % nv)));
    }
  return c;
}

Cage cage_of_size(int64_t n) {
  // nu ≈ 2·nv so the torus is not square (square grids double every multiplicity).
  const int nv = static_cast<int>(std::sqrt(static_cast<double>(n) / 2.0));
  return torus(static_cast<int>(n / nv), nv);
}

const Bytes kKey(32, 7);

Bits message() {
  DetRng r(1);
  Bits b(32);
  for (auto& x : b) x = static_cast<std::uint8_t>(r.next_u64() & 1);
  return b;
}

void BM_Prepare(benchmark::State& st) {
  Cage c = cage_of_size(st.range(0));
  for (auto _ : st) benchmark::DoNotOptimize(prepare_cage(c, WatermarkOptions{}));
  st.counters["vertices"] = static_cast<double>(c.num_vertices());
}

void BM_Insert(benchmark::State& st) {
  Cage c = cage_of_size(st.range(0));
  Prepared p = prepare_cage(c, WatermarkOptions{});
  Bits m = message();
  for (auto _ : st) benchmark::DoNotOptimize(embed_positions(c, p, m, kKey));
  st.counters["coefficients"] = static_cast<double>(p.plan.used());
}

void BM_Extract(benchmark::State& st) {
  Cage c = cage_of_size(st.range(0));
  Prepared p = prepare_cage(c, WatermarkOptions{});
  Bits m = message();
  Positions marked = embed_positions(c, p, m, kKey);
  for (auto _ : st) benchmark::DoNotOptimize(extract(p.plan, p.analysis, marked, kKey, m));
}

}  // namespace

BENCHMARK(BM_Prepare)
    ->Arg(100)
    ->Arg(1000)
    ->Arg(10000)
    ->Arg(100000)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1)
    ->Repetitions(3)
    ->ReportAggregatesOnly(true);
BENCHMARK(BM_Insert)
    ->Arg(100)
    ->Arg(1000)
    ->Arg(10000)
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(3)
    ->ReportAggregatesOnly(true);
BENCHMARK(BM_Extract)
    ->Arg(100)
    ->Arg(1000)
    ->Arg(10000)
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(3)
    ->ReportAggregatesOnly(true);
BENCHMARK_MAIN();
