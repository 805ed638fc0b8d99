// Verify on tessellated suspects: synchronisation + extraction of a marked cage from
// suspects of about 10k, 100k and 1M triangles, on ONE core (TBB limited to one thread).
//
//   bench_sync [--benchmark_filter=...]          (Google Benchmark flags)
//
// The cage is a generated 25 x 25 quad torus (625 control points, a realistic cage size), marked
// with 32 bits at alpha = 0.005. Two kinds of suspect per size:
//   Exact/N    the marked cage subdivided (OpenSubdiv) and triangulated: levels 2, 3 and 5 give
//              20k, 80k and 1.28M triangles. Verify takes the vertex-order path (sync step 1).
//   Surface/N  a finer subdivision simplified (OpenMesh quadric decimation) to exactly N/2
//              vertices, N = 10k, 100k, 1M triangles, then relabelled: no vertex fit applies,
//              so verify registers, detects the level and runs the surface fit (steps 2-5).
//   SurfaceMoved/N  the same suspect rotated, scaled and moved (random similarity, seed 31):
//              the registration's full moment search runs, and the torus's surface symmetry
//              (a half-turn its cage does not share) gives pose trials in the fit.
//   RejectUnmarked/N  the SurfaceMoved recipe from the unmarked original: not detected.
//   RejectOtherShape/N  the same recipe from another asset (a fatter torus with five waves):
//              not detected; the shape gate rejects it before registration.
//   RejectUnmarkedNoised/N  RejectUnmarked's suspect plus zero-mean noise of +-0.4 % of the
//              bbox per coordinate (paper 4.4's noise): not detected.
//   RejectUnmarkedCoarse/N  the unmarked original simplified to N/8 vertices (2x the cage's at
//              10k, 20x at 100k), re-tessellated flat (every triangle split 1-to-4) to N
//              triangles, relabelled and moved: the facets' chordal error stays. Not detected.
//   RejectSimilarOtherAsset/N  the SurfaceMoved recipe from ANOTHER asset of similar shape (the
//              torus with four waves, same topology), marked with the same key and message:
//              passes the shape gate, not detected.
// CAGEMARK_BENCH_BLEND=a: the unmarked suspects (Unmarked, Noised, Coarse) made from the
// original with the mark blended in at strength a (0 = unmarked, 1 = marked).
// Each iteration runs what `cagemark verify` runs after reading the files: verify_cage()
// (synchronisation, the global affine fit, extraction from the fitted cage and from every
// alternative vertex map of the correspondence — the cage's near-automorphisms — with the
// false-alarm probability corrected for the maps tried). Suspects are built once, outside the
// timed loop. Reported: median of 3 repetitions (wall time, one thread); counters bits_matched,
// registration_ms (step 2 of the last run) and poses (registration poses the surface fit tried).
// The process runs with the CLI's heap policy (core/heap_policy.h; CAGEMARK_HEAP=default for
// glibc's defaults).
#include <benchmark/benchmark.h>
#include <tbb/global_control.h>

#include <array>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <map>
#include <memory>

#include "attacks/attacks.h"
#include "attacks/tessellate.h"
#include "core/heap_policy.h"
#include "pipeline/verify.h"
#include "watermark/mark.h"

using namespace cagemark;

namespace {

constexpr double kPi = 3.14159265358979323846;

Cage torus(int nu, int nv, double tube = 0.35, int waves = 3) {
  Cage c;
  c.name = "torus";
  c.topology.num_vertices = static_cast<std::size_t>(nu * nv);
  c.positions.resize(nu * nv, 3);
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      const double u = 2 * kPi * i / nu, v = 2 * kPi * j / nv;
      const double r = tube * (1 + 0.25 * std::cos(waves * u) * std::sin(2 * v));
      c.positions.row(i * nv + j) << (1 + r * std::cos(v)) * std::cos(u),
          (1 + r * std::cos(v)) * std::sin(u), r * std::sin(v) + 0.15 * std::cos(u);
    }
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      c.topology.face_sizes.push_back(4);
      for (auto [a, b] : {std::pair{i, j}, {i + 1, j}, {i + 1, j + 1}, {i, j + 1}})
        c.topology.face_vertices.push_back(static_cast<std::uint32_t>((a % nu) * nv + (b % nv)));
    }
  return c;
}

// Every triangle split 1-to-4 at its edge midpoints (shared midpoints merged): a finer
// tessellation of the same flat facets.
Cage split_flat(const Cage& m) {
  Cage out;
  out.name = m.name;
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> mid;
  std::vector<Eigen::RowVector3d> pts;
  for (Eigen::Index i = 0; i < m.positions.rows(); ++i) pts.push_back(m.positions.row(i));
  auto midpoint = [&](std::uint32_t a, std::uint32_t b) {
    const auto key = std::minmax(a, b);
    auto it = mid.find({key.first, key.second});
    if (it != mid.end()) return it->second;
    pts.push_back(0.5 * (m.positions.row(a) + m.positions.row(b)));
    const auto id = static_cast<std::uint32_t>(pts.size() - 1);
    mid.emplace(std::pair{key.first, key.second}, id);
    return id;
  };
  std::size_t o = 0;
  for (std::size_t f = 0; f < m.topology.face_sizes.size(); o += m.topology.face_sizes[f++]) {
    const std::uint32_t a = m.topology.face_vertices[o], b = m.topology.face_vertices[o + 1],
                        c = m.topology.face_vertices[o + 2];
    const std::uint32_t ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
    for (auto t : {std::array{a, ab, ca}, {ab, b, bc}, {ca, bc, c}, {ab, bc, ca}}) {
      out.topology.face_sizes.push_back(3);
      for (std::uint32_t v : t) out.topology.face_vertices.push_back(v);
    }
  }
  out.topology.num_vertices = pts.size();
  out.positions.resize(static_cast<Eigen::Index>(pts.size()), 3);
  for (std::size_t i = 0; i < pts.size(); ++i)
    out.positions.row(static_cast<Eigen::Index>(i)) = pts[i];
  return out;
}

struct Fixture {
  Cage original;
  Prepared prepared;
  Bits message = Bits(32, 1);
  Cage marked;
  Bytes key = Bytes(32, 0x5a);
  std::map<std::string, Cage> suspects;
  CageRecord record;  // what verify_cage reads: the original cage, the plan and the message

  Fixture()
      : original(torus(25, 25)),
        prepared(prepare_cage(original, WatermarkOptions{})),
        marked(original) {
    DetRng r(2007);
    for (auto& b : message) b = static_cast<std::uint8_t>(r.next_u64() & 1);
    marked.positions = embed_positions(original, prepared, message, key);
    record.original = original;
    record.plan = prepared.plan;
    record.message = message;
  }

  // The unmarked suspects' source: the original, or with CAGEMARK_BENCH_BLEND=a the mark
  // blended in at strength a (O + a (M - O)), to measure what the early rejection gives up.
  Cage blended() const {
    Cage c = original;
    if (const char* e = std::getenv("CAGEMARK_BENCH_BLEND"))
      c.positions = original.positions + std::atof(e) * (marked.positions - original.positions);
    return c;
  }

  // Decimated to `triangles` from the first level of `source` with at least twice as many.
  static Cage decimated(const Cage& source, long triangles) {
    int level = 1;
    while (2 * 625 * (1L << (2 * level)) < 2 * triangles) ++level;
    return simplify_mesh(triangulate_mesh(subdivide_mesh(source, level)),
                         static_cast<std::size_t>(triangles / 2));
  }

  // Relabelled (seed 9) and moved (seed 31), as a copy from other tools comes.
  static Cage relabelled_and_moved(Cage s) {
    DetRng rng(9);
    const Reordered r = reorder(s.topology, s.positions, rng);
    s.topology = r.topology;
    DetRng move(31);
    s.positions = random_similarity(move, 1.0).apply(r.positions);
    return s;
  }

  const Cage& suspect(const std::string& kind, long triangles) {
    const std::string name = kind + "/" + std::to_string(triangles);
    auto it = suspects.find(name);
    if (it != suspects.end()) return it->second;
    Cage s;
    if (kind == "moved") {
      s = suspect("surface", triangles);
      DetRng rng(31);
      s.positions = random_similarity(rng, 1.0).apply(s.positions);
    } else if (kind == "noised") {
      s = suspect("unmarked", triangles);
      DetRng rng(3);
      s.positions = noise_symmetric(s.positions, 0.004, rng);
    } else if (kind == "coarse") {
      const Cage fine = triangulate_mesh(subdivide_mesh(blended(), 3));
      s = relabelled_and_moved(
          split_flat(simplify_mesh(fine, static_cast<std::size_t>(triangles / 8))));
    } else if (kind == "similar") {
      // Another asset (four waves instead of three) marked with the same key and message.
      const Cage other = torus(25, 25, 0.35, 4);
      Cage other_marked = other;
      other_marked.positions =
          embed_positions(other, prepare_cage(other, WatermarkOptions{}), message, key);
      s = relabelled_and_moved(decimated(other_marked, triangles));
    } else if (kind == "unmarked" || kind == "other") {
      // The moved suspect's recipe from the ORIGINAL cage, or from another asset (a fatter
      // torus with five waves: same topology and size, another shape).
      const Cage source = kind == "unmarked" ? blended() : torus(25, 25, 0.6, 5);
      s = relabelled_and_moved(decimated(source, triangles));
    } else if (kind == "exact") {
      const int level = triangles <= 20000 ? 2 : triangles <= 100000 ? 3 : 5;
      s = triangulate_mesh(subdivide_mesh(marked, level));
    } else {
      s = decimated(marked, triangles);
      DetRng rng(9);
      const Reordered r = reorder(s.topology, s.positions, rng);
      s.topology = r.topology;
      s.positions = r.positions;
    }
    return suspects.emplace(name, std::move(s)).first->second;
  }
};

Fixture& fixture() {
  static Fixture f;
  return f;
}

void run(benchmark::State& state, const std::string& kind) {
  static tbb::global_control one_core(tbb::global_control::max_allowed_parallelism, 1);
  Fixture& f = fixture();
  const Cage& s = f.suspect(kind, state.range(0));
  std::size_t bits = 0, poses = 1;
  double registration_ms = 0;
  std::string level, mode;
  for (auto _ : state) {
    const CageVerdict v = verify_cage(f.record, f.prepared.analysis, s.topology, s.positions, f.key,
                                      Align::Affine, kDefaultThreshold);
    bits = v.extraction.bits_matched;
    const nlohmann::json& d = v.synchronisation;
    if (const char* e = std::getenv("CAGEMARK_BENCH_DETAILS");
        e && *e == '1' && v.correspondence == "none" && d.is_object())
      std::cerr << kind << "/" << state.range(0) << " rejected " << d.dump() << "\n";
    if (v.correspondence == "none") {
      level = "-";
      mode = "no correspondence: " + v.reason.substr(0, 60);
    } else if (d.is_object()) {
      level = d["level"].get<std::string>();
      mode = d["mode"].get<std::string>();
      // Step 2's share of the time, and how many registration poses the surface fit tried.
      if (d.contains("timings_ms") && d["timings_ms"].contains("registration"))
        registration_ms = d["timings_ms"]["registration"].get<double>();
      if (d.contains("pose_trials") && !d["pose_trials"].empty()) poses = d["pose_trials"].size();
      // CAGEMARK_BENCH_DETAILS=1: the synchronisation report (timings_ms, level scores,
      // residuals) of every run on stderr, for profiling.
      if (const char* e = std::getenv("CAGEMARK_BENCH_DETAILS"); e && *e == '1')
        std::cerr << kind << "/" << state.range(0) << " bits " << bits << " cages tried "
                  << v.candidates_tried << " " << d.dump() << "\n";
    }
    benchmark::DoNotOptimize(bits);
  }
  state.counters["triangles"] = static_cast<double>(s.topology.num_faces());
  state.counters["bits_matched"] = static_cast<double>(bits);
  state.counters["registration_ms"] = registration_ms;
  state.counters["poses"] = static_cast<double>(poses);
  state.SetLabel("level " + level + ", " + mode);
}

void BM_VerifyExact(benchmark::State& state) { run(state, "exact"); }
void BM_VerifySurface(benchmark::State& state) { run(state, "surface"); }
void BM_VerifySurfaceMoved(benchmark::State& state) { run(state, "moved"); }
// Non-matching suspects (must be rejected: not detected, and fast).
void BM_RejectUnmarked(benchmark::State& state) { run(state, "unmarked"); }
void BM_RejectOtherShape(benchmark::State& state) { run(state, "other"); }
void BM_RejectUnmarkedNoised(benchmark::State& state) { run(state, "noised"); }
void BM_RejectUnmarkedCoarse(benchmark::State& state) { run(state, "coarse"); }
void BM_RejectSimilarOtherAsset(benchmark::State& state) { run(state, "similar"); }

}  // namespace

BENCHMARK(BM_VerifyExact)
    ->Arg(10000)
    ->Arg(100000)
    ->Arg(1000000)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1)
    ->Repetitions(3)
    ->ReportAggregatesOnly(true);
BENCHMARK(BM_VerifySurface)
    ->Arg(10000)
    ->Arg(100000)
    ->Arg(1000000)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1)
    ->Repetitions(3)
    ->ReportAggregatesOnly(true);
BENCHMARK(BM_VerifySurfaceMoved)
    ->Arg(10000)
    ->Arg(100000)
    ->Arg(1000000)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1)
    ->Repetitions(3)
    ->ReportAggregatesOnly(true);

BENCHMARK(BM_RejectUnmarked)
    ->Arg(10000)
    ->Arg(100000)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1)
    ->Repetitions(3)
    ->ReportAggregatesOnly(true);
BENCHMARK(BM_RejectOtherShape)
    ->Arg(10000)
    ->Arg(100000)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1)
    ->Repetitions(3)
    ->ReportAggregatesOnly(true);
BENCHMARK(BM_RejectUnmarkedNoised)
    ->Arg(10000)
    ->Arg(100000)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1)
    ->Repetitions(3)
    ->ReportAggregatesOnly(true);
BENCHMARK(BM_RejectUnmarkedCoarse)
    ->Arg(10000)
    ->Arg(100000)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1)
    ->Repetitions(3)
    ->ReportAggregatesOnly(true);
BENCHMARK(BM_RejectSimilarOtherAsset)
    ->Arg(10000)
    ->Arg(100000)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1)
    ->Repetitions(3)
    ->ReportAggregatesOnly(true);

// BENCHMARK_MAIN with the allocator policy of the cagemark executable first
// (core/heap_policy.h), so that the process measured allocates as `cagemark verify` does.
int main(int argc, char** argv) {
  apply_heap_policy();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
