#pragma once
/// \file bench.h
/// The robustness bench (paper Sec. 4.3, Figs. 11–13): for each cage, attack and strength,
/// `trials` embeddings with random 32-bit messages and random keys, attack, extraction; mean
/// correlation per variant. Variants: the paper's four (simple/LFF × repetition/conv, at equal
/// coefficient count, no spreading, no global fit) and our extensions (affine fit at verify,
/// spreading over spare coefficients, both).
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "mesh/cage.h"
#include "pipeline/suspect.h"
#include "watermark/options.h"

namespace cagemark {

struct BenchVariant {
  std::string name;  ///< e.g. "lff+conv", "lff+conv+spread+affine"
  Modulation modulation = Modulation::LFF;
  CodeKind code = CodeKind::Convolutional;
  bool spread = false;
  bool paper_combining = true;  ///< Eq. 19's plain mean (paper) vs weighted combining
  Align align = Align::None;
  /// Invariant / Auto: the symmetry-aware layout (spectral on an asymmetric cage; Auto also on a
  /// mirror-only one).
  LayoutChoice layout = LayoutChoice::Spectral;
};
/// The paper's four variants, the three extension variants (spectral layout), and the
/// symmetry-aware ones: the last extension on the invariant carriers for any group
/// ("invariant+affine") and as the default `--layout auto` chooses ("auto+affine").
std::vector<BenchVariant> default_variants();

struct BenchAttack {
  std::string name;               ///< "noise", "noise-sym", "scale", "quantize", "symmetrise"
  std::vector<double> strengths;  ///< E, E, S, bits, or E of noise-sym put before the group average
};
/// The robustness attacks of attacks/registry.h with their strengths, then "symmetrise" (noise
/// ±E·side on every coordinate, then the average over the cage's whole symmetry group).
std::vector<BenchAttack> default_attacks();
/// The default attacks named in `names`, in the default order (UsageError naming the choices
/// when a name is not a bench attack).
std::vector<BenchAttack> bench_attacks_named(const std::vector<std::string>& names);
/// Per-vertex tolerance of the symmetrisation attacker's group, found on the unmarked cage
/// (fraction of the bbox side).
constexpr double kBenchSymmetryTolerance = 0.01;

struct BenchConfig {
  std::vector<std::string> cage_paths;
  std::vector<BenchAttack> attacks = default_attacks();
  std::vector<BenchVariant> variants = default_variants();
  std::size_t trials = 100;
  std::size_t bits = 32;
  double alpha = kDefaultAlpha;
  int rate_inverse = 0;  ///< 0 = auto per cage (the same for all variants)
  std::uint64_t seed = 2007;
  int jobs = 0;  ///< 0 = all cores (TBB); results do not depend on it
};

struct BenchRow {
  std::string cage, attack, variant;
  double strength = 0;
  std::size_t trials = 0, vertices = 0, coefficients = 0;
  double mean_correlation = 0, min_correlation = 0, mean_ber = 0, detected_fraction = 0;
  double mean_bits = 0, min_bits = 0;  ///< message bits recovered
  /// What the attack cost: RMS vertex distance of the attacked cage from the original (before
  /// any fit; fraction of the bbox side), and the marked cage's own for comparison.
  double attack_rms = 0, mark_rms = 0;
};

struct DistortionRow {
  std::string cage, variant;
  std::size_t coefficients = 0;
  double l1 = 0, l2 = 0, linf = 0;  ///< limit surface, level 3, fraction of bbox side
};

struct BenchResult {
  std::vector<BenchRow> rows;
  std::vector<DistortionRow> distortion;
};

/// Runs the bench; `progress(done, total)` is called from the calling thread.
BenchResult run_bench(const BenchConfig& config,
                      const std::function<void(std::size_t, std::size_t)>& progress = {});

std::string bench_csv(const BenchResult& r);
std::string distortion_csv(const BenchResult& r);
/// One SVG per (cage, attack): mean correlation (%) against strength, one polyline per variant,
/// like the paper's Figs. 11–13.
std::string bench_svg(const BenchResult& r, const std::string& cage, const std::string& attack);

}  // namespace cagemark
