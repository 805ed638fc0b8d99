// Google Benchmark of the spectral basis: compute_basis (dense below SpectralOptions::
// dense_max_vertices, Spectra above) and coefficients() on torus-grid cages of ~100, ~1k, ~10k
// and ~100k vertices, with usable = 103 (32 bits at rate 1/3 plus the code tail).
// Torus grids are the hard case for the partial solver: most eigenvalues are 2-, 4- or 8-fold.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>

#include "mesh/cage.h"
#include "spectral/basis.h"

namespace {

using namespace cagemark;

constexpr std::size_t kUsable = 103;

/// Closed nu by nv quad torus (graph C_nu × C_nv) with its usual embedding.
Cage torus_cage(std::uint32_t nu, std::uint32_t nv) {
  Cage c;
  c.topology.num_vertices = nu * nv;
  c.positions.resize(nu * nv, 3);
  auto id = [&](std::uint32_t i, std::uint32_t j) { return (j % nv) * nu + (i % nu); };
  for (std::uint32_t j = 0; j < nv; ++j)
    for (std::uint32_t i = 0; i < nu; ++i) {
      const double u = 6.283185307179586 * i / nu, v = 6.283185307179586 * j / nv;
      c.positions.row(id(i, j)) << (2 + 0.7 * std::cos(v)) * std::cos(u),
          (2 + 0.7 * std::cos(v)) * std::sin(u), 0.7 * std::sin(v);
      c.topology.face_sizes.push_back(4);
      c.topology.face_vertices.insert(c.topology.face_vertices.end(),
                                      {id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return c;
}

/// Sizes: 10×10 = 100, 40×25 = 1000, 100×100 = 10000, 400×250 = 100000 vertices.
Cage cage_for(std::int64_t n) {
  switch (n) {
    case 100:
      return torus_cage(10, 10);
    case 1000:
      return torus_cage(40, 25);
    case 10000:
      return torus_cage(100, 100);
    default:
      return torus_cage(400, 250);
  }
}

std::size_t usable_for(const Cage& c) { return std::min(kUsable, c.num_vertices() - 1); }

void BM_ComputeBasis(benchmark::State& state) {
  const Cage c = cage_for(state.range(0));
  const std::size_t usable = usable_for(c);
  std::string solver;
  std::size_t k = 0;
  for (auto _ : state) {
    SpectralBasis b = compute_basis(c.topology, usable);
    solver = b.solver;
    k = b.size();
    benchmark::DoNotOptimize(b.vectors.data());
  }
  state.SetLabel(solver + ", k=" + std::to_string(k));
  state.counters["vertices"] = static_cast<double>(c.num_vertices());
}

void BM_Coefficients(benchmark::State& state) {
  const Cage c = cage_for(state.range(0));
  const SpectralBasis b = compute_basis(c.topology, usable_for(c));
  for (auto _ : state) {
    Eigen::MatrixXd coef = coefficients(b, c.positions);
    benchmark::DoNotOptimize(coef.data());
  }
  state.counters["vertices"] = static_cast<double>(c.num_vertices());
}

}  // namespace

BENCHMARK(BM_ComputeBasis)->Arg(100)->Arg(1000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ComputeBasis)->Arg(10000)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_ComputeBasis)->Arg(100000)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK(BM_Coefficients)
    ->Arg(100)
    ->Arg(1000)
    ->Arg(10000)
    ->Arg(100000)
    ->Unit(benchmark::kMicrosecond);

BENCHMARK_MAIN();
