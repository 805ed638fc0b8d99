// Google Benchmark: refine() and surface_distortion() on closed quad tori of ~200 and ~2k
// vertices (Catmull-Clark, level 3). Built with the other benches (bench/CMakeLists.txt):
// build/bench/bench_subdiv.
#include <benchmark/benchmark.h>

#include <cmath>

#include "core/prf.h"
#include "metrics/distortion.h"
#include "subdiv/stencil_table.h"
#include "subdiv/subdivide.h"

namespace {

using namespace cagemark;

// nu x nv torus cage (R = 2, r = 0.7): nu*nv vertices and quads.
Cage torus(int nu, int nv) {
  Cage c;
  c.topology.num_vertices = static_cast<std::size_t>(nu * nv);
  c.positions.resize(nu * nv, 3);
  const double pi = std::acos(-1.0);
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      const double u = 2 * pi * i / nu, v = 2 * pi * j / nv;
      c.positions.row(i * nv + j) << (2 + 0.7 * std::cos(v)) * std::cos(u),
          (2 + 0.7 * std::cos(v)) * std::sin(u), 0.7 * std::sin(v);
    }
  auto id = [&](int a, int b) { return static_cast<std::uint32_t>((a % nu) * nv + (b % nv)); };
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      c.topology.face_sizes.push_back(4);
      c.topology.face_vertices.insert(c.topology.face_vertices.end(),
                                      {id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return c;
}

// Arg 0 -> 10x20 = 200 vertices, arg 1 -> 40x50 = 2000 vertices.
Cage cage_for(const benchmark::State& state) {
  return state.range(0) == 0 ? torus(10, 20) : torus(40, 50);
}

Positions marked_of(const Cage& c) {
  DetRng rng(7);
  Positions m = c.positions;
  for (Eigen::Index i = 0; i < m.rows(); ++i)
    for (int k = 0; k < 3; ++k) m(i, k) += 0.002 * rng.uniform(-1, 1);
  return m;
}

void BM_Refine3(benchmark::State& state) {
  const Cage c = cage_for(state);
  for (auto _ : state) {
    Refinement r = refine(c, 3);
    benchmark::DoNotOptimize(r.S.nonZeros());
  }
  state.counters["cage_vertices"] = static_cast<double>(c.num_vertices());
}
BENCHMARK(BM_Refine3)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// The same S through Far::StencilTableFactoryReal<double> (what refine() is checked against).
void BM_StencilTableFactory3(benchmark::State& state) {
  const Cage c = cage_for(state);
  for (auto _ : state) {
    SparseRows S = stencil_table_matrix(c, 3);
    benchmark::DoNotOptimize(S.nonZeros());
  }
}
BENCHMARK(BM_StencilTableFactory3)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_Refine3Limit(benchmark::State& state) {
  const Cage c = cage_for(state);
  for (auto _ : state) {
    Refinement r = refine(c, 3, true);
    benchmark::DoNotOptimize(r.S.nonZeros());
  }
}
BENCHMARK(BM_Refine3Limit)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// Original and marked cage refined together without S (what surface_distortion does).
void BM_RefinePositions3TwoSets(benchmark::State& state) {
  const Cage c = cage_for(state);
  const std::vector<Positions> sets{c.positions, marked_of(c)};
  for (auto _ : state) {
    RefinedPositions rp = refine_positions(c, sets, 3);
    benchmark::DoNotOptimize(rp.positions[1].data());
  }
}
BENCHMARK(BM_RefinePositions3TwoSets)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_Apply3(benchmark::State& state) {
  const Cage c = cage_for(state);
  const Refinement r = refine(c, 3);
  for (auto _ : state) {
    Positions p = apply(r, c.positions);
    benchmark::DoNotOptimize(p.data());
  }
}
BENCHMARK(BM_Apply3)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

void BM_SurfaceDistortion3(benchmark::State& state) {
  const Cage c = cage_for(state);
  const Positions m = marked_of(c);
  std::size_t samples = 0;
  for (auto _ : state) {
    const Distortion d = surface_distortion(c, m, 3);
    samples = d.samples;
    benchmark::DoNotOptimize(d.l2);
  }
  state.counters["samples"] = static_cast<double>(samples);
}
BENCHMARK(BM_SurfaceDistortion3)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_SurfaceDistortion3GivenRefinement(benchmark::State& state) {
  const Cage c = cage_for(state);
  const Positions m = marked_of(c);
  const Refinement r = refine(c, 3);
  for (auto _ : state) {
    const Distortion d = surface_distortion(r, c.positions, m);
    benchmark::DoNotOptimize(d.l2);
  }
}
BENCHMARK(BM_SurfaceDistortion3GivenRefinement)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
